find_package(GTest REQUIRED)
include(GoogleTest)

# Tests read the real recordings beside the clone when they are there (and skip saying so
# when not); nothing from ../shared is copied into the repository.
set(IMUCAL_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "shared real data folder")

function(imucal_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE imucal_testing imucal_sim GTest::gtest_main PkgConfig::MATIO
                        nlohmann_json::nlohmann_json)
  # Tests keep -Wall -Wextra but not the library's -Wconversion (index arithmetic everywhere).
  target_compile_options(${name} PRIVATE -Wall -Wextra $<$<BOOL:${IMUCAL_WERROR}>:-Werror>)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    IMUCAL_SHARED_DATA="${IMUCAL_SHARED_DATA}"
    IMUCAL_BATCH_EXE="$<TARGET_FILE:imucal-batch>"
    IMUCAL_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
    IMUCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
imucal_test(contract_test contract/model_contract_test.cpp contract/solver_contract_test.cpp)
imucal_test(recovery_test recovery/recovery_test.cpp recovery/efficiency_test.cpp recovery/hand_session_test.cpp recovery/gyro_test.cpp)
imucal_test(course_test course/course_test.cpp)
# One test program per area of lib/src (and of plugins/: readers, exporters).
imucal_test(fit_test fit/flight_mag_test.cpp fit/flight_lookup_test.cpp fit/flight_combine_test.cpp fit/flight_solve_test.cpp)
imucal_test(detect_test detect/static_detector_test.cpp detect/rejected_readings_test.cpp)
imucal_test(plugin_support_test plugin_support/algebraic_fit_test.cpp plugin_support/dual_test.cpp)
imucal_test(judge_test judge/compass_check_test.cpp judge/orientation_test.cpp judge/field_test.cpp judge/field_epochs_test.cpp judge/quality_test.cpp)
imucal_test(firmware_test firmware/firmware_params_test.cpp)
imucal_test(io_test io/output_file_test.cpp io/gps_time_test.cpp)
imucal_test(readers_test readers/readers_test.cpp readers/log_readers_test.cpp readers/mat_reader_test.cpp
            readers/csv_parallel_test.cpp readers/dataflash_parallel_test.cpp readers/ulog_packed_test.cpp)
imucal_test(exporters_test exporters/export_test.cpp exporters/thermal_export_test.cpp exporters/interference_export_test.cpp)
imucal_test(report_test report/result_text_test.cpp report/svg_plot_test.cpp)
imucal_test(live_unit_test live/live_link_test.cpp live/session_safety_test.cpp)
imucal_test(capi_test capi/c_api_test.cpp)
imucal_test(real_data_test real/xsens_test.cpp)
imucal_test(pipeline_test pipeline/read_stage_test.cpp pipeline/position_stage_test.cpp pipeline/streams_stage_test.cpp
            pipeline/decalibrate_stage_test.cpp pipeline/features_stage_test.cpp pipeline/fit_stage_test.cpp
            pipeline/dip_stage_test.cpp pipeline/judge_stage_test.cpp pipeline/plots_stage_test.cpp
            pipeline/result_stage_test.cpp pipeline/calibrate_input_test.cpp pipeline/gyro_stage_test.cpp
            pipeline/thermal_stage_test.cpp pipeline/flight_stage_test.cpp pipeline/compasses_stage_test.cpp
            pipeline/combine_test.cpp pipeline/throttle_fallback_test.cpp)
add_dependencies(pipeline_test imucal-batch)
if(TARGET imucal-tui)
  imucal_test(tui_layout_test tui/screen_layout_test.cpp tui/progress_text_test.cpp ${PROJECT_SOURCE_DIR}/tools/imucal-tui/screen_layout.cpp
              ${PROJECT_SOURCE_DIR}/tools/imucal-tui/progress_text.cpp)
  target_include_directories(tui_layout_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/imucal-tui)
  target_link_libraries(tui_layout_test PRIVATE fmt::fmt)
endif()
imucal_test(cli_test cli/cli_test.cpp cli/cli_safety_test.cpp cli/cli_messages_test.cpp cli/cli_combine_test.cpp)
add_dependencies(cli_test imucal-batch)

# Python tests (independent implementations from PyPI, installed by scripts/test.sh into .venv).
add_test(NAME python_tests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/run.sh)
set_tests_properties(python_tests PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
  ENVIRONMENT "IMUCAL_BATCH=$<TARGET_FILE:imucal-batch>;IMUCAL_SHARED_DATA=${IMUCAL_SHARED_DATA};IMUCAL_SIM=$<TARGET_FILE:imucal-sim>;IMUCAL_TUI=$<TARGET_FILE:imucal-tui>;PYTHONPATH=${PROJECT_BINARY_DIR}/python")

# Live link against a simulated board (pymavlink on a pty), the screen under tmux, and the codec
# both ways against pymavlink.
add_executable(codec_tool live/codec_tool.cpp)
target_link_libraries(codec_tool PRIVATE imucal_testing nlohmann_json::nlohmann_json)
add_test(NAME live_tests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/live/run.sh)
set_tests_properties(live_tests PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1500
  ENVIRONMENT "IMUCAL_BATCH=$<TARGET_FILE:imucal-batch>;IMUCAL_TUI=$<TARGET_FILE:imucal-tui>;IMUCAL_CODEC_TOOL=$<TARGET_FILE:codec_tool>")

# Out-of-tree host against an installed copy.
add_test(NAME install_consumer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/run.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
