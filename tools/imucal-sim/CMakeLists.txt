# The simulator is a small library so that tests and benchmarks share it with the tool.
add_library(imucal_sim STATIC simulate.cpp hand_motion.cpp sensor_specs.cpp warmup.cpp warmup_logs.cpp flight.cpp flight_log.cpp)
target_include_directories(imucal_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(imucal_sim PUBLIC imucal_objects PRIVATE imucal_warnings)
add_executable(imucal-sim main.cpp tlog_out.cpp)
target_link_libraries(imucal-sim PRIVATE imucal_sim imucal::imucal CLI11::CLI11 fmt::fmt imucal_warnings)
