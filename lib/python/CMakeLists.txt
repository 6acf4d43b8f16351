# The Python module (pybind11, Debian's pybind11-dev). Built when pybind11 is found; installed
# into <prefix>/lib/pythonX.Y/site-packages/imucal so that `import imucal` works with that
# folder on PYTHONPATH.
find_package(Python3 COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND OR NOT Python3_FOUND)
  message(STATUS "imucal: pybind11 or Python development files not found; the Python module is not built")
  return()
endif()
pybind11_add_module(_imucal imucal_module.cpp)
target_link_libraries(_imucal PRIVATE imucal::imucal)
set(IMUCAL_PY_DIR ${CMAKE_BINARY_DIR}/python/imucal)
set_target_properties(_imucal PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${IMUCAL_PY_DIR}
                      INSTALL_RPATH "$ORIGIN/../../..")
# The package's pure-Python files beside the module (re-copied when one changes).
set(IMUCAL_PY_FILES imucal/__init__.py imucal/table.py)
foreach(f ${IMUCAL_PY_FILES})
  configure_file(${f} ${CMAKE_BINARY_DIR}/python/${f} COPYONLY)
endforeach()
set(IMUCAL_PYTHON_SITE "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "where the Python module is installed, relative to the prefix")
install(TARGETS _imucal LIBRARY DESTINATION ${IMUCAL_PYTHON_SITE}/imucal)
install(FILES ${IMUCAL_PY_FILES} DESTINATION ${IMUCAL_PYTHON_SITE}/imucal)
