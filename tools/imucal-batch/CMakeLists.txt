add_executable(imucal-batch main.cpp batch_cli.cpp batch_run.cpp batch_job.cpp batch_combine.cpp batch_text.cpp compass_text.cpp batch_list.cpp sample_export.cpp)
target_link_libraries(imucal-batch PRIVATE imucal::imucal CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json Threads::Threads imucal_warnings)
install(TARGETS imucal-batch RUNTIME DESTINATION bin)
