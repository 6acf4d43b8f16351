add_executable(imucal-wmm-convert main.cpp)
target_link_libraries(imucal-wmm-convert PRIVATE imucal::imucal imucal_warnings)
