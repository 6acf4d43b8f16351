find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
add_subdirectory(imucal-batch)
add_subdirectory(imucal-sim)
