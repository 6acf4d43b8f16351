add_executable(imucal-wmm-convert main.cpp)
target_link_libraries(imucal-wmm-convert PRIVATE imucal::imucal imucal_warnings)

# WMM2025 is bundled (data/magnetic). The other epochs and WMMHR2025 are NOAA's files in the
# shared data beside the clone (CI has it); they are converted into <build>/magnetic, which
# the library searches, and never copied into the repository. With the tools only: a host that
# add_subdirectory()s imucal builds the library alone (and gets the bundled WMM2025).
set(IMUCAL_SHARED_WMM_DIR "${PROJECT_SOURCE_DIR}/../shared/data/wmm" CACHE PATH
    "folder of NOAA's WMM2010.COF, WMM2015v2.COF, WMM2020.COF and WMMHR2025.COF, converted at build time")
set(_wmm_out "${PROJECT_BINARY_DIR}/magnetic")
set(_wmm_files "")
set(_wmm_absent "")
foreach(_pair IN ITEMS WMM2010:wmm2010 WMM2015v2:wmm2015v2 WMM2020:wmm2020 WMMHR2025:wmmhr2025)
  string(REPLACE ":" ";" _pair "${_pair}")
  list(GET _pair 0 _cof)
  list(GET _pair 1 _name)
  set(_in "${IMUCAL_SHARED_WMM_DIR}/${_cof}.COF")
  if(NOT EXISTS "${_in}")
    list(APPEND _wmm_absent ${_cof})
    continue()
  endif()
  add_custom_command(OUTPUT "${_wmm_out}/${_name}.wmm" "${_wmm_out}/${_name}.wmm.cof"
                     COMMAND ${CMAKE_COMMAND} -E make_directory "${_wmm_out}"
                     COMMAND imucal-wmm-convert "${_in}" "${_wmm_out}" ${_name}
                     DEPENDS imucal-wmm-convert "${_in}"
                     COMMENT "Converting ${_cof}.COF to GeographicLib's ${_name}.wmm"
                     VERBATIM)
  list(APPEND _wmm_files "${_wmm_out}/${_name}.wmm" "${_wmm_out}/${_name}.wmm.cof")
endforeach()
add_custom_target(imucal_wmm_models ALL DEPENDS ${_wmm_files})
if(_wmm_absent)
  list(JOIN _wmm_absent ", " _wmm_absent)
  message(WARNING "imucal: ${_wmm_absent} not found in ${IMUCAL_SHARED_WMM_DIR}: only the bundled WMM2025 is "
                  "available, and logs dated outside 2025-2030 get its field extrapolated, with a warning "
                  "(set IMUCAL_SHARED_WMM_DIR to NOAA's coefficient files)")
else()
  message(STATUS "imucal: WMM2010, WMM2015v2, WMM2020 and WMMHR2025 converted at build time from ${IMUCAL_SHARED_WMM_DIR}")
endif()
if(_wmm_files AND (PROJECT_IS_TOP_LEVEL OR IMUCAL_INSTALL))
  install(FILES ${_wmm_files} DESTINATION ${CMAKE_INSTALL_DATADIR}/imucal/magnetic)
endif()
