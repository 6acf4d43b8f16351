# Built-in plugins: each folder adds its sources to imucal_objects and is registered by
# Registry::with_builtins() through its explicit register_<name>() function.
foreach(p models/diag_k models/misalign models/ellipsoid models/gyro_misalign
          solvers/ceres_lm solvers/ellipsoid_lsq solvers/course_lm
          readers/csv readers/psp readers/mat readers/imutk_text readers/tlog readers/ulog readers/dataflash
          exporters/json exporters/px4_params exporters/ardupilot_params)
  add_subdirectory(${p})
endforeach()
target_sources(imucal_objects PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/builtins.cpp)
