target_sources(imucal_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/dataflash.cpp ${CMAKE_CURRENT_SOURCE_DIR}/dataflash_format.cpp
               ${CMAKE_CURRENT_SOURCE_DIR}/dataflash_decode.cpp)
