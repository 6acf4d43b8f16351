# libFuzzer targets; configure with clang and -DIMUCAL_FUZZ=ON (scripts/fuzz.sh does it, with
# AddressSanitizer and UndefinedBehaviorSanitizer on everything).
function(imucal_fuzz_target name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE imucal_testing)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

# One per reader.
foreach(reader ulog dataflash tlog csv psp imutk_text)
  imucal_fuzz_target(fuzz_${reader} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${reader} PRIVATE IMUCAL_FUZZ_READER="${reader}")
endforeach()

# The live session over arbitrary vehicle bytes.
imucal_fuzz_target(fuzz_session fuzz_session.cpp)

# The calibration pipeline after the readers, over arbitrary sample values.
imucal_fuzz_target(fuzz_calibrate fuzz_calibrate.cpp)

# Parameter files (--decal-params) and the firmware calibrations built from them.
imucal_fuzz_target(fuzz_params fuzz_params.cpp)
