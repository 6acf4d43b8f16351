# libFuzzer targets, one per reader; configure with clang and -DIMUCAL_FUZZ=ON
# (scripts/fuzz.sh does it, with AddressSanitizer and UndefinedBehaviorSanitizer).
foreach(reader ulog dataflash tlog csv psp imutk_text)
  add_executable(fuzz_${reader} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${reader} PRIVATE IMUCAL_FUZZ_READER="${reader}")
  target_link_libraries(fuzz_${reader} PRIVATE imucal_testing)
  target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
endforeach()

# The live session over arbitrary vehicle bytes.
add_executable(fuzz_session fuzz_session.cpp)
target_link_libraries(fuzz_session PRIVATE imucal_testing)
target_compile_options(fuzz_session PRIVATE -fsanitize=fuzzer)
target_link_options(fuzz_session PRIVATE -fsanitize=fuzzer)
