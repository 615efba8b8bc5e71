# The C++ library libcablerobot, its executables and micro-benchmarks.
# Sources are collected per layer (model, solvers, simulation, control); each layer
# depends only on the ones before it.
file(GLOB_RECURSE CABLEROBOT_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# Built-in robots: the TOML files in cpp/robots are compiled into the library, so that
# load_robot("dual_stage") works the same from C++, the executables and Python.
file(GLOB CABLEROBOT_ROBOT_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/robots/*.toml)
set(_builtin_entries "")
foreach(robot_file IN LISTS CABLEROBOT_ROBOT_FILES)
  get_filename_component(robot_name ${robot_file} NAME_WE)
  file(READ ${robot_file} robot_text)
  string(APPEND _builtin_entries
    "    {\"${robot_name}\", R\"cablerobot_toml(${robot_text})cablerobot_toml\"},\n")
endforeach()
set(CABLEROBOT_BUILTIN_ROBOTS "${_builtin_entries}")
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/builtin_robots.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/builtin_robots.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CABLEROBOT_ROBOT_FILES})

add_library(cablerobot ${CABLEROBOT_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/builtin_robots.cpp)
add_library(cablerobot::cablerobot ALIAS cablerobot)
target_include_directories(cablerobot PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(cablerobot
  PUBLIC Eigen3::Eigen
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared
          tomlplusplus::tomlplusplus ${LAPACK_LIBRARIES})
target_compile_options(cablerobot PRIVATE -Wall -Wextra -Wpedantic)
if(CABLEROBOT_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native CABLEROBOT_HAS_MARCH_NATIVE)
  if(NOT CABLEROBOT_HAS_MARCH_NATIVE)
    message(FATAL_ERROR "CABLEROBOT_NATIVE_ARCH: the compiler does not accept -march=native; "
                        "configure with -DCABLEROBOT_NATIVE_ARCH=OFF")
  endif()
  # PUBLIC: everything that shares Eigen types with the library (tests, executables, the
  # Python module) must be compiled for the same vector width (Eigen's alignment ABI).
  target_compile_options(cablerobot PUBLIC -march=native)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 reports its own AVX-512 intrinsics (`__m512d __Y = __Y;`) as maybe-uninitialised
    # wherever Eigen uses them: a false positive that would bury real warnings.
    target_compile_options(cablerobot PRIVATE -Wno-maybe-uninitialized)
  endif()
endif()
# Bad input must raise, never abort: Eigen's assertions stay off in Release builds, and every
# public function checks its argument sizes itself.

if(CABLEROBOT_BUILD_APPS)
  file(GLOB CABLEROBOT_APPS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
  foreach(app_source IN LISTS CABLEROBOT_APPS)
    get_filename_component(app_name ${app_source} NAME_WE)
    string(REPLACE "_" "-" app_target ${app_name})
    add_executable(${app_target} ${app_source})
    target_link_libraries(${app_target} PRIVATE cablerobot)
  endforeach()
endif()

if(CABLEROBOT_BUILD_BENCHMARKS)
  file(GLOB CABLEROBOT_BENCHES CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/benchmarks/cpp/*.cpp)
  foreach(bench_source IN LISTS CABLEROBOT_BENCHES)
    get_filename_component(bench_name ${bench_source} NAME_WE)
    add_executable(${bench_name} ${bench_source})
    target_link_libraries(${bench_name} PRIVATE cablerobot)
  endforeach()
endif()
