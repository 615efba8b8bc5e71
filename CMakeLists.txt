# cablerobot: multi-stage cable-driven parallel robots (model, CARE, SDRE, simulation).
#
# Plain CMake builds the C++ library, its tests and the standalone executable:
#   cmake -S . -B build/cpp -G Ninja -DCABLEROBOT_BUILD_TESTS=ON && cmake --build build/cpp -j2
# scikit-build-core (pip install .) additionally builds the pybind11 module cablerobot._core.
cmake_minimum_required(VERSION 3.18)
project(cablerobot VERSION 0.1.0 LANGUAGES C CXX)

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
if(DEFINED SKBUILD)
  set(_python_default ON)
else()
  set(_python_default OFF)
endif()
option(CABLEROBOT_BUILD_PYTHON "Build the pybind11 module cablerobot._core" ${_python_default})
# The control loop's matrices are small (24 x 24): they run fastest as Eigen kernels compiled
# for the CPU at hand (AVX2/AVX-512), about 5x faster than a 24 x 24 dgemm of Debian's generic
# OpenBLAS build. Turn off for binaries that must run on other (older) x86-64 CPUs.
option(CABLEROBOT_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" ON)

# Dependencies come from Debian packages (see README: "Dependencies").
find_package(Eigen3 3.4 REQUIRED CONFIG)          # libeigen3-dev
find_package(SUNDIALS 6 REQUIRED CONFIG)          # libsundials-dev (CVODE)
find_package(LAPACK REQUIRED)                     # liblapack-dev / libopenblas-dev
find_package(tomlplusplus 3 REQUIRED CONFIG)      # libtomlplusplus-dev (robot files)

add_subdirectory(cpp)

if(CABLEROBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(CABLEROBOT_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
