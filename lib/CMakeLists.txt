include(GenerateExportHeader)

# All library code (core + built-in plugins) compiles once into this OBJECT library. The
# shared `imucal` and the static `imucal_testing` (which lets tests reach imucal::detail
# despite hidden visibility) are both made from it.
add_library(imucal_objects OBJECT
  src/types.cpp
  src/expected.cpp
  src/sample_sink.cpp
  src/static_detector.cpp
  src/orientation.cpp
  src/feature_point.cpp
  src/sensor_model.cpp
  src/solver.cpp
  src/registry.cpp
  src/firmware_params.cpp
  src/decalibrate.cpp
  src/input.cpp
  src/calibrate.cpp
  src/result_text.cpp
  src/result_json.cpp
  src/atomic_write.cpp
  src/field_model.cpp
  src/quality.cpp
  src/projection.cpp
  src/mavlink.cpp
  src/svg_plot.cpp
  src/report_html.cpp
  src/detail/algebraic_fit.cpp
  src/detail/weighted_problem.cpp
  src/detail/rotations.cpp
  src/detail/text_parse.cpp
)
target_include_directories(imucal_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
target_compile_definitions(imucal_objects PRIVATE imucal_EXPORTS
  IMUCAL_VERSION_STRING="${PROJECT_VERSION}"
  IMUCAL_SOURCE_MAGNETIC_DIR="${PROJECT_SOURCE_DIR}/data/magnetic"
  IMUCAL_INSTALL_MAGNETIC_DIR="${CMAKE_INSTALL_PREFIX}/share/imucal/magnetic")
set_target_properties(imucal_objects PROPERTIES CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(imucal_objects PUBLIC Eigen3::Eigen
  PRIVATE Ceres::ceres PkgConfig::MATIO ${GeographicLib_LIBRARIES} nlohmann_json::nlohmann_json Threads::Threads
          imucal_warnings)
generate_export_header(imucal_objects BASE_NAME imucal
  EXPORT_FILE_NAME ${CMAKE_CURRENT_BINARY_DIR}/include/imucal/export.hpp)

add_library(imucal SHARED)
target_link_libraries(imucal PUBLIC imucal_objects)
set_target_properties(imucal PROPERTIES VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR} CXX_VISIBILITY_PRESET hidden)
add_library(imucal::imucal ALIAS imucal)

add_library(imucal_testing STATIC)
target_link_libraries(imucal_testing PUBLIC imucal_objects Ceres::ceres)
target_include_directories(imucal_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
