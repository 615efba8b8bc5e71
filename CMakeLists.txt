# cablerobot: multi-stage cable-driven parallel robots (model, CARE, SDRE, simulation).
#
# Plain CMake builds the C++ library (one target per layer, docs/architecture.md), its tests,
# the standalone executables and the installable package (cmake --install, docs/embedded.md):
#   cmake -S . -B build/cpp -G Ninja -DCABLEROBOT_BUILD_TESTS=ON && cmake --build build/cpp -j2
# scikit-build-core (pip install .) additionally builds the pybind11 module cablerobot._core
# and puts cablerobot-run (and the controller/plant processes) into the wheel's scripts.
cmake_minimum_required(VERSION 3.18)

# The version is written once, in pyproject.toml: scikit-build-core passes it as
# SKBUILD_PROJECT_VERSION; plain CMake reads it from the file.
if(DEFINED SKBUILD_PROJECT_VERSION)
  set(_cablerobot_version "${SKBUILD_PROJECT_VERSION}")
else()
  file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml" _version_line
       REGEX "^version[ \t]*=[ \t]*\"[^\"]*\"")
  string(REGEX REPLACE "^version[ \t]*=[ \t]*\"([0-9]+(\\.[0-9]+)*)[^\"]*\".*" "\\1"
         _cablerobot_version "${_version_line}")
  if(NOT _cablerobot_version MATCHES "^[0-9]+(\\.[0-9]+)*$")
    message(FATAL_ERROR "cablerobot: cannot read the version from pyproject.toml "
                        "(expected a line 'version = \"X.Y.Z\"' in [project], got '${_version_line}')")
  endif()
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
               "${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml")
endif()
project(cablerobot VERSION ${_cablerobot_version} LANGUAGES C CXX)

# The compiler cache (Debian's ccache, installed by scripts/setup.sh) when present and no
# launcher was chosen: rebuilds of unchanged sources (a second clone, the mutation run, the
# sanitizer tree) come from the cache. CCACHE_BASEDIR makes its keys relative to this tree, so
# clones in other folders share the entries.
find_program(CABLEROBOT_CCACHE ccache)
if(CABLEROBOT_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER AND NOT DEFINED ENV{CMAKE_CXX_COMPILER_LAUNCHER})
  set(CMAKE_C_COMPILER_LAUNCHER "${CMAKE_COMMAND};-E;env;CCACHE_BASEDIR=${CMAKE_CURRENT_SOURCE_DIR};${CABLEROBOT_CCACHE}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CMAKE_COMMAND};-E;env;CCACHE_BASEDIR=${CMAKE_CURRENT_SOURCE_DIR};${CABLEROBOT_CCACHE}")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CABLEROBOT_BUILD_TESTS "Build the C++ tests (ctest)" OFF)
option(CABLEROBOT_BUILD_APPS "Build the standalone executables" ON)
option(CABLEROBOT_BUILD_BENCHMARKS "Build the C++ micro-benchmarks" ON)
option(CABLEROBOT_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
if(DEFINED SKBUILD)
  set(_python_default ON)
else()
  set(_python_default OFF)
endif()
option(CABLEROBOT_BUILD_PYTHON "Build the pybind11 module cablerobot._core" ${_python_default})
# The control loop's matrices are small (24 x 24): they run fastest as Eigen kernels compiled
# for the CPU at hand (AVX2/AVX-512). That binary runs only on CPUs like the build machine's,
# so the default is portable (x86-64-v3, CABLEROBOT_X86_64_LEVEL in cmake/CablerobotCpuLevel.cmake,
# or armv8-a): wheels and installed packages travel.
# scripts/setup.sh turns it on for the local builds. It never reaches the installed package's
# usage requirements (see cpp/CMakeLists.txt).
option(CABLEROBOT_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" OFF)

# Dependencies come from Debian packages (see docs/dependencies.md).
find_package(Eigen3 3.4 REQUIRED CONFIG)          # libeigen3-dev
include(cmake/CablerobotSundials.cmake)           # libsundials-dev (CVODE), 6.4 <= version < 7
find_package(LAPACK REQUIRED)                     # liblapack-dev / libopenblas-dev
find_package(tomlplusplus 3 REQUIRED CONFIG)      # libtomlplusplus-dev (robot files)

add_subdirectory(cpp)
include(cmake/CablerobotCpuLevel.cmake)  # portable x86-64 builds: the instruction-set level

if(CABLEROBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(CABLEROBOT_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()

if(CABLEROBOT_BUILD_FUZZ AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt")
  add_subdirectory(fuzz)
endif()

include(cmake/CablerobotInstall.cmake)  # cmake --install: headers, libraries, package config
