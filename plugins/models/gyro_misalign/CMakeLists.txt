target_sources(imucal_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/gyro_misalign.cpp)
