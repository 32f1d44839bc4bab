include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(BRECCIA_CMAKE_INSTALL_DIR "${CMAKE_INSTALL_DATADIR}/cmake/breccia"
    CACHE STRING "Where breccia-config.cmake is installed, relative to the prefix")

install(TARGETS breccia EXPORT breccia-targets)
install(DIRECTORY include/breccia DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(EXPORT breccia-targets
  NAMESPACE breccia::
  DESTINATION "${BRECCIA_CMAKE_INSTALL_DIR}")

configure_package_config_file(
  "${CMAKE_CURRENT_SOURCE_DIR}/cmake/breccia-config.cmake.in"
  "${CMAKE_CURRENT_BINARY_DIR}/breccia-config.cmake"
  INSTALL_DESTINATION "${BRECCIA_CMAKE_INSTALL_DIR}")
# Header-only: the package fits any architecture.
write_basic_package_version_file(
  "${CMAKE_CURRENT_BINARY_DIR}/breccia-config-version.cmake"
  COMPATIBILITY SameMinorVersion
  ARCH_INDEPENDENT)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/breccia-config.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/breccia-config-version.cmake"
  DESTINATION "${BRECCIA_CMAKE_INSTALL_DIR}")
install(FILES LICENSE README.md DESTINATION "${CMAKE_INSTALL_DOCDIR}")
