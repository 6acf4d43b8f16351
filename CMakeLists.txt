cmake_minimum_required(VERSION 3.25)
project(imucal VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Accelerometer and magnetometer calibration for Pixhawk-class boards")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(IMUCAL_BUILD_TOOLS "Build imucal-batch and friends" ${PROJECT_IS_TOP_LEVEL})
option(IMUCAL_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(IMUCAL_BUILD_BENCHMARKS "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(IMUCAL_WERROR "Treat warnings as errors" ${PROJECT_IS_TOP_LEVEL})
option(IMUCAL_FUZZ "Build libFuzzer targets (clang; sanitizers on everything)" OFF)
if(IMUCAL_FUZZ)
  # fuzzer-no-link: coverage feedback from the library itself, not only from the fuzz targets.
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(nlohmann_json 3 REQUIRED)
find_package(GeographicLib REQUIRED)
find_package(fmt REQUIRED)

# Warnings for our own targets only; a host project that add_subdirectory()s us keeps its flags.
add_library(imucal_warnings INTERFACE)
target_compile_options(imucal_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict> $<$<BOOL:${IMUCAL_WERROR}>:-Werror>)

include(GNUInstallDirs)
add_subdirectory(lib)
add_subdirectory(plugins)
# The WMM epochs beside the bundled WMM2025, converted at build time (tools/imucal-wmm), so
# always built, with or without the other tools.
add_subdirectory(tools/imucal-wmm)
option(IMUCAL_BUILD_PYTHON "build the Python module (needs pybind11-dev)" ${PROJECT_IS_TOP_LEVEL})
if(IMUCAL_BUILD_PYTHON)
  add_subdirectory(lib/python)
endif()

if(IMUCAL_BUILD_TOOLS)
  add_subdirectory(tools)
  if(PROJECT_IS_TOP_LEVEL OR IMUCAL_INSTALL)
    install(FILES docs/man/imucal-batch.1 docs/man/imucal-tui.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  endif()
endif()
if(IMUCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(IMUCAL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(IMUCAL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
