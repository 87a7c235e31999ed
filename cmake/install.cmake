# `cmake --install BUILD --prefix P`: the headers, the libraries, the drift program and
# P/lib/cmake/drift/ (driftConfig.cmake, its version file and the exported targets
# drift::core and, when built, drift::viz). A separate project then needs only
#   find_package(drift 0.2 REQUIRED)
#   target_link_libraries(app PRIVATE drift::core)
include(CMakePackageConfigHelpers)

set(DRIFT_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/drift)
set(_targets drift_core drift_host_flags)
if(DRIFT_HAVE_VIZ)
  list(APPEND _targets drift_viz)
endif()
install(TARGETS ${_targets} EXPORT driftTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/include/drift DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  PATTERN "*.in" EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/include/drift/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/drift)
if(DRIFT_HAVE_VIZ)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/viz/include/drift/viz DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/drift)
endif()
install(EXPORT driftTargets NAMESPACE drift:: DESTINATION ${DRIFT_INSTALL_CMAKEDIR})

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/driftConfig.cmake.in
  ${PROJECT_BINARY_DIR}/driftConfig.cmake INSTALL_DESTINATION ${DRIFT_INSTALL_CMAKEDIR})
# Before 1.0 a minor version may change the API (docs/API.md): 0.2.x satisfies 0.2 only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/driftConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/driftConfig.cmake ${PROJECT_BINARY_DIR}/driftConfigVersion.cmake
  DESTINATION ${DRIFT_INSTALL_CMAKEDIR})
