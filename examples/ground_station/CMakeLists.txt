# A minimal ground station: links the installed libimucal in five lines.
cmake_minimum_required(VERSION 3.20)
project(imucal_ground_station C CXX)
find_package(imucal 0.1 CONFIG REQUIRED)
add_executable(ground_station ground_station.cpp)
target_link_libraries(ground_station PRIVATE imucal::imucal)
add_executable(ground_station_c ground_station.c)
target_link_libraries(ground_station_c PRIVATE imucal::imucal)
