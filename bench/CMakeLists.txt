find_package(benchmark REQUIRED)
add_executable(imucal_bench bench_solvers.cpp)
target_link_libraries(imucal_bench PRIVATE imucal_testing imucal_sim benchmark::benchmark)
