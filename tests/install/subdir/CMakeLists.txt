# A host that builds imucal as a subdirectory with its own (laxer) flags.
cmake_minimum_required(VERSION 3.25)
project(imucal_subdir_host CXX)
set(CMAKE_CXX_STANDARD 20)
add_subdirectory(${IMUCAL_SOURCE} imucal)
add_executable(host ${CMAKE_CURRENT_SOURCE_DIR}/../consumer/main.cpp)
target_link_libraries(host PRIVATE imucal::imucal)
