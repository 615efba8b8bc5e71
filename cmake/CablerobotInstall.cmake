# Install rules (docs/embedded.md, "Installing the C++ package").
#
# Plain CMake: cmake --install <build> --prefix <prefix> puts
#   <prefix>/include/cablerobot/<layer>/*.hpp       the headers
#   <prefix>/lib/libcablerobot.a, libcablerobot.so   all layers, static and shared
#   <prefix>/bin/cablerobot-run, ...                 the executables (CABLEROBOT_BUILD_APPS)
#   <prefix>/lib/cmake/cablerobot/                   cablerobotConfig.cmake, its version file,
#                                                    the exported targets, the SUNDIALS finder
# so that another project does find_package(cablerobot 0.1) and links cablerobot::cablerobot
# (examples/cpp-consumer). A wheel (scikit-build-core) installs only the Python module and the
# executables (into the environment's bin/).
include(GNUInstallDirs)

if(DEFINED SKBUILD)
  if(CABLEROBOT_BUILD_APPS)
    install(TARGETS ${CABLEROBOT_APP_TARGETS} RUNTIME DESTINATION ${SKBUILD_SCRIPTS_DIR})
  endif()
  return()
endif()

include(CMakePackageConfigHelpers)
set(CABLEROBOT_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cablerobot)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/cpp/include/cablerobot
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.hpp")
install(TARGETS cablerobot_static cablerobot_shared EXPORT cablerobotTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(CABLEROBOT_BUILD_APPS)
  install(TARGETS ${CABLEROBOT_APP_TARGETS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT cablerobotTargets NAMESPACE cablerobot::
        DESTINATION ${CABLEROBOT_CMAKE_INSTALL_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/cablerobotConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cablerobotConfig.cmake INSTALL_DESTINATION ${CABLEROBOT_CMAKE_INSTALL_DIR})
# 0.x: a minor version may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cablerobotConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cablerobotConfig.cmake
              ${PROJECT_BINARY_DIR}/cablerobotConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/CablerobotSundials.cmake
        DESTINATION ${CABLEROBOT_CMAKE_INSTALL_DIR})
