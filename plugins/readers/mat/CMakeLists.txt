target_sources(imucal_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/mat.cpp ${CMAKE_CURRENT_SOURCE_DIR}/matio_lazy.cpp)
