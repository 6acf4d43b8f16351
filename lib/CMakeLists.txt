include(GenerateExportHeader)
include(GNUInstallDirs)

# All library code (core + built-in plugins) compiles once into this OBJECT library. The
# shared `imucal` and the static `imucal_testing` (which lets tests reach imucal::detail
# despite hidden visibility) are both made from it.
add_library(imucal_objects OBJECT
  src/fit/types.cpp
  src/fit/expected.cpp
  src/io/sample_sink.cpp
  src/detect/rejected_readings.cpp
  src/detect/static_detector.cpp
  src/fit/gyro_calibrate.cpp
  src/fit/gyro_bias.cpp
  src/fit/flight_mag.cpp
  src/fit/flight_mag_data.cpp
  src/fit/flight_mag_solve.cpp
  src/detect/hold_tracker.cpp
  src/detect/hold_tracker_parts.cpp
  src/detect/hold_judge.cpp
  src/judge/orientation.cpp
  src/fit/feature_point.cpp
  src/fit/sensor_model.cpp
  src/fit/solver.cpp
  src/fit/registry.cpp
  src/firmware/firmware_params.cpp
  src/firmware/decal_params.cpp
  src/firmware/device_slot.cpp
  src/firmware/decalibrate.cpp
  src/io/input.cpp
  src/fit/calibrate.cpp
  src/judge/dip.cpp
  src/pipeline/stage_read.cpp
  src/pipeline/stage_position.cpp
  src/pipeline/stage_streams.cpp
  src/pipeline/stage_decalibrate.cpp
  src/pipeline/stage_thermal.cpp
  src/thermal/thermal_fit.cpp
  src/thermal/ardupilot_tcal.cpp
  src/thermal/warmup_still.cpp
  src/report/thermal_json.cpp
  src/report/thermal_html.cpp
  src/pipeline/stage_features.cpp
  src/pipeline/flight_fit.cpp
  src/pipeline/log_calibration.cpp
  src/pipeline/combine_match.cpp
  src/pipeline/combine_inputs.cpp
  src/pipeline/stage_fit.cpp
  src/pipeline/stage_dip.cpp
  src/pipeline/stage_judge.cpp
  src/pipeline/stage_plots.cpp
  src/pipeline/stage_compasses.cpp
  src/judge/sensor_rotations.cpp
  src/judge/compass_match.cpp
  src/judge/compass_rotation.cpp
  src/judge/compass_consistency.cpp
  src/judge/flight_heading.cpp
  src/report/compass_json.cpp
  src/report/flight_html.cpp
  src/pipeline/stage_result.cpp
  src/pipeline/calibrate_input.cpp
  src/pipeline/judged_result.cpp
  src/pipeline/options_json.cpp
  src/report/result_text.cpp
  src/report/result_json.cpp
  src/io/atomic_write.cpp
  src/io/gps_time.cpp
  src/io/output_paths.cpp
  src/judge/field_model.cpp
  src/judge/field_model_choice.cpp
  src/judge/wmm_convert.cpp
  src/judge/quality.cpp
  src/judge/projection.cpp
  src/mavlink/mavlink.cpp
  src/mavlink/mavlink_messages.cpp
  src/live/session.cpp
  src/link/serial_link.cpp
  src/link/udp_link.cpp
  src/link/usb_boards.cpp
  src/live/session_link.cpp
  src/live/session_params.cpp
  src/live/session_collect.cpp
  src/live/snapshot_json.cpp
  src/capi/c_api.cpp
  src/capi/c_api_session.cpp
  src/report/svg_plot.cpp
  src/report/report_html.cpp
  src/plugin_support/algebraic_fit.cpp
  src/plugin_support/weighted_problem.cpp
  src/detail/rotations.cpp
  src/plugin_support/stream_checks.cpp
)
target_include_directories(imucal_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
target_compile_definitions(imucal_objects PRIVATE imucal_EXPORTS
  IMUCAL_VERSION_STRING="${PROJECT_VERSION}"
  IMUCAL_SOURCE_MAGNETIC_DIR="${PROJECT_SOURCE_DIR}/data/magnetic"
  IMUCAL_BUILD_MAGNETIC_DIR="${PROJECT_BINARY_DIR}/magnetic"
  IMUCAL_INSTALL_MAGNETIC_DIR="${CMAKE_INSTALL_FULL_DATADIR}/imucal/magnetic")
set_target_properties(imucal_objects PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
# matio is loaded by the .mat reader when it first reads a file (plugins/readers/mat/matio_lazy.cpp),
# not at every start: only its headers and its soname here.
find_library(IMUCAL_MATIO_LIBRARY NAMES matio HINTS ${MATIO_LIBRARY_DIRS})
set(IMUCAL_MATIO_SONAME "libmatio.so")
if(IMUCAL_MATIO_LIBRARY AND CMAKE_OBJDUMP)
  execute_process(COMMAND ${CMAKE_OBJDUMP} -p ${IMUCAL_MATIO_LIBRARY} OUTPUT_VARIABLE _matio_dump ERROR_QUIET)
  if(_matio_dump MATCHES "SONAME[ \t]+([^ \t\r\n]+)")
    set(IMUCAL_MATIO_SONAME "${CMAKE_MATCH_1}")
  endif()
endif()
target_include_directories(imucal_objects PRIVATE ${MATIO_INCLUDE_DIRS})
target_compile_definitions(imucal_objects PRIVATE IMUCAL_MATIO_SONAME="${IMUCAL_MATIO_SONAME}")
target_link_libraries(imucal_objects PUBLIC Eigen3::Eigen
  PRIVATE Ceres::ceres PkgConfig::LIBUSB ${GeographicLib_LIBRARIES} ${CMAKE_DL_LIBS} nlohmann_json::nlohmann_json fmt::fmt Threads::Threads
          imucal_warnings)
generate_export_header(imucal_objects BASE_NAME imucal
  EXPORT_FILE_NAME ${CMAKE_CURRENT_BINARY_DIR}/include/imucal/export.hpp)

add_library(imucal SHARED)
# The objects and their dependencies (Ceres, matio, GeographicLib, ...) stay private: a host
# needs only the headers and Eigen.
target_link_libraries(imucal PRIVATE imucal_objects PUBLIC Eigen3::Eigen)
target_include_directories(imucal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(imucal PUBLIC cxx_std_20)
set_target_properties(imucal PROPERTIES VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR} CXX_VISIBILITY_PRESET hidden
                      EXPORT_NAME imucal)
add_library(imucal::imucal ALIAS imucal)

if(PROJECT_IS_TOP_LEVEL OR IMUCAL_INSTALL)
  include(CMakePackageConfigHelpers)
  install(TARGETS imucal EXPORT imucalTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/imucal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/imucal/export.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/imucal)
  install(FILES ${PROJECT_SOURCE_DIR}/data/magnetic/wmm2025.wmm ${PROJECT_SOURCE_DIR}/data/magnetic/wmm2025.wmm.cof
          DESTINATION ${CMAKE_INSTALL_DATADIR}/imucal/magnetic)
  install(EXPORT imucalTargets NAMESPACE imucal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imucal)
  configure_package_config_file(cmake/imucalConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/imucalConfig.cmake
                                INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imucal)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/imucalConfigVersion.cmake
                                   VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/imucalConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/imucalConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/imucal)
  # pkg-config files find the prefix from their own place (${pcfiledir}): "../.." for
  # lib/pkgconfig, one more ".." per level of a deeper libdir (lib/x86_64-linux-gnu).
  if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
    set(IMUCAL_PC_TO_PREFIX "")
    file(RELATIVE_PATH IMUCAL_PC_TO_PREFIX "${CMAKE_INSTALL_LIBDIR}/pkgconfig" "${CMAKE_INSTALL_PREFIX}")
  else()
    set(IMUCAL_PC_TO_PREFIX "..")
    string(REPLACE "/" ";" _imucal_libdir_parts "${CMAKE_INSTALL_LIBDIR}")
    foreach(_part IN LISTS _imucal_libdir_parts)
      string(APPEND IMUCAL_PC_TO_PREFIX "/..")
    endforeach()
  endif()
  foreach(pc imucal imucal++)
    configure_file(cmake/${pc}.pc.in ${CMAKE_CURRENT_BINARY_DIR}/${pc}.pc @ONLY)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${pc}.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  endforeach()
endif()

add_library(imucal_testing STATIC)
target_link_libraries(imucal_testing PUBLIC imucal_objects Ceres::ceres)
target_include_directories(imucal_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
