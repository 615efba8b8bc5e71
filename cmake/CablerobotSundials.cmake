# Finds SUNDIALS (CVODE with its serial vector, dense matrix and dense linear solver) and checks
# that its version is one the code supports: 6.4 <= version < 7. SUNDIALS 7 removed the
# error-handler API the CVODE wrapper uses (CVodeSetErrHandlerFn) and changed SUNContext_Create;
# Debian 12 ships 6.4.1, Debian 13 ships 7.x (install 6.x elsewhere and point
# CABLEROBOT_SUNDIALS_ROOT at it).
#
# Two ways, both ending in the imported targets SUNDIALS::cvode_shared,
# SUNDIALS::nvecserial_shared, SUNDIALS::sunmatrixdense_shared and
# SUNDIALS::sunlinsoldense_shared:
#   - by default SUNDIALS's own package configuration (SUNDIALSConfig.cmake);
#   - with CABLEROBOT_SUNDIALS_ROOT=<prefix>, the headers and the four libraries under <prefix>
#     only (<prefix>/include, <prefix>/lib[/<multiarch>]), without SUNDIALS's configuration:
#     for a tree unpacked from .deb files, as the arm64 build does (scripts/arm64.sh), where
#     that configuration would ask for every SUNDIALS library and MPI/PETSc/hypre.
# Also used by the installed cablerobotConfig.cmake, so consumers find the same SUNDIALS.
set(CABLEROBOT_SUNDIALS_ROOT "${CABLEROBOT_SUNDIALS_ROOT}" CACHE PATH
    "Prefix of a SUNDIALS 6.x install to use without its CMake configuration (empty: find_package)")
set(_cablerobot_sundials_components cvode nvecserial sunmatrixdense sunlinsoldense)

if(CABLEROBOT_SUNDIALS_ROOT)
  find_path(CABLEROBOT_SUNDIALS_INCLUDE_DIR sundials/sundials_config.h
            PATHS "${CABLEROBOT_SUNDIALS_ROOT}/include" NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
  if(NOT CABLEROBOT_SUNDIALS_INCLUDE_DIR)
    message(FATAL_ERROR "cablerobot: CABLEROBOT_SUNDIALS_ROOT=${CABLEROBOT_SUNDIALS_ROOT} has no "
                        "include/sundials/sundials_config.h")
  endif()
  file(STRINGS "${CABLEROBOT_SUNDIALS_INCLUDE_DIR}/sundials/sundials_config.h" _version_line
       REGEX "#define SUNDIALS_VERSION \"")
  string(REGEX REPLACE ".*\"([0-9.]+)\".*" "\\1" SUNDIALS_VERSION "${_version_line}")
  set(_cablerobot_sundials_where "${CABLEROBOT_SUNDIALS_ROOT}")
  foreach(component IN LISTS _cablerobot_sundials_components)
    find_library(CABLEROBOT_SUNDIALS_${component}_LIBRARY sundials_${component}
                 PATHS "${CABLEROBOT_SUNDIALS_ROOT}/lib/${CMAKE_LIBRARY_ARCHITECTURE}"
                       "${CABLEROBOT_SUNDIALS_ROOT}/lib" "${CABLEROBOT_SUNDIALS_ROOT}/lib64"
                 NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
    if(NOT CABLEROBOT_SUNDIALS_${component}_LIBRARY)
      message(FATAL_ERROR "cablerobot: no libsundials_${component} under "
                          "CABLEROBOT_SUNDIALS_ROOT=${CABLEROBOT_SUNDIALS_ROOT}/lib")
    endif()
    if(NOT TARGET SUNDIALS::${component}_shared)
      add_library(SUNDIALS::${component}_shared UNKNOWN IMPORTED)
      set_target_properties(SUNDIALS::${component}_shared PROPERTIES
        IMPORTED_LOCATION "${CABLEROBOT_SUNDIALS_${component}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${CABLEROBOT_SUNDIALS_INCLUDE_DIR}")
    endif()
  endforeach()
else()
  find_package(SUNDIALS REQUIRED CONFIG)
  set(_cablerobot_sundials_where "${SUNDIALS_DIR}")
endif()

if(SUNDIALS_VERSION VERSION_LESS 6.4 OR NOT SUNDIALS_VERSION VERSION_LESS 7)
  message(FATAL_ERROR
    "cablerobot needs SUNDIALS 6.4 <= version < 7, found ${SUNDIALS_VERSION} "
    "(${_cablerobot_sundials_where}). The CVODE wrapper uses the SUNDIALS 6 API "
    "(CVodeSetErrHandlerFn, SUNContext_Create(void*, ...)) that SUNDIALS 7 removed. Install "
    "SUNDIALS 6.4 (Debian 12: libsundials-dev) and pass -DSUNDIALS_DIR=<its lib/cmake/sundials> "
    "or -DCABLEROBOT_SUNDIALS_ROOT=<its prefix>.")
endif()
