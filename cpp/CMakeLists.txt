# The C++ library: one target per layer, each depending only on the layers it declares
# (docs/architecture.md, "Layers"):
#
#         base                   what every layer shares: the number formatter of messages
#        /    \
#   model     solvers            robot files, kinematics, dynamics | CARE and its kernels
#      \       /
#       control                  controllers (need the model and the CARE)
#          |
#      simulation                trajectories, CVODE, monitors, the closed-loop simulator
#          |
#       realtime                 the controller on a machine: datagram protocol, fixed-rate loop
#          |
#   apps, bindings, benchmarks   (through the umbrella target cablerobot)
#
# Each layer's headers are visible only to the layers that depend on it: a layer's target
# exposes an include directory of its own (build/.../layers/<layer>/include, holding a link
# cablerobot/<layer> to cpp/include/cablerobot/<layer>), so an include against the layering
# fails to compile ("No such file or directory"); tests/cpp/layering shows it.
#
# A layer's sources are every cpp/src/<layer>/*.cpp and its headers every
# cpp/include/cablerobot/<layer>/*.hpp (globbed: new files need no CMake edit).
set(CABLEROBOT_LAYERS base model solvers trajectory control simulation analysis realtime)
set(CABLEROBOT_LAYER_DEPENDS_base "")
set(CABLEROBOT_LAYER_DEPENDS_model base)
set(CABLEROBOT_LAYER_DEPENDS_solvers base)
set(CABLEROBOT_LAYER_DEPENDS_trajectory model)
set(CABLEROBOT_LAYER_DEPENDS_control model solvers)
set(CABLEROBOT_LAYER_DEPENDS_simulation control model trajectory)
set(CABLEROBOT_LAYER_DEPENDS_analysis model trajectory)
set(CABLEROBOT_LAYER_DEPENDS_realtime simulation)

# Every directory in cpp/src must be a layer (else its sources would silently not be built).
file(GLOB _source_dirs LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/src
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
foreach(dir IN LISTS _source_dirs)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/src/${dir} AND NOT dir IN_LIST CABLEROBOT_LAYERS)
    message(FATAL_ERROR "cpp/src/${dir} is not a layer (${CABLEROBOT_LAYERS}); add it to "
                        "CABLEROBOT_LAYERS in cpp/CMakeLists.txt with its dependencies")
  endif()
endforeach()

# Compile flags of the build tree only (never part of an installed target's usage
# requirements): -march=native when CABLEROBOT_NATIVE_ARCH, for the layers and for everything
# in the tree that shares Eigen types with them (tests, executables, the Python module),
# which must be compiled for the same vector width (Eigen's alignment ABI).
add_library(cablerobot_build_flags INTERFACE)
if(CABLEROBOT_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native CABLEROBOT_HAS_MARCH_NATIVE)
  if(NOT CABLEROBOT_HAS_MARCH_NATIVE)
    message(FATAL_ERROR "CABLEROBOT_NATIVE_ARCH: the compiler does not accept -march=native; "
                        "configure with -DCABLEROBOT_NATIVE_ARCH=OFF")
  endif()
  target_compile_options(cablerobot_build_flags INTERFACE -march=native)
endif()
# Warnings of the library's own sources.
add_library(cablerobot_warnings INTERFACE)
target_compile_options(cablerobot_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(CABLEROBOT_NATIVE_ARCH AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports its own AVX-512 intrinsics (`__m512d __Y = __Y;`) as maybe-uninitialised
  # wherever Eigen uses them: a false positive that would bury real warnings.
  target_compile_options(cablerobot_warnings INTERFACE -Wno-maybe-uninitialized)
endif()
# Bad input must raise, never abort: Eigen's assertions stay off in Release builds, and every
# public function checks its argument sizes itself.

set(CABLEROBOT_LAYER_INCLUDE_ROOT ${CMAKE_CURRENT_BINARY_DIR}/layers)
foreach(layer IN LISTS CABLEROBOT_LAYERS)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/${layer}/*.cpp)
  if(layer STREQUAL "model")
    list(APPEND _sources ${CMAKE_CURRENT_BINARY_DIR}/builtin_robots.cpp)
  endif()
  add_library(cablerobot_${layer} STATIC ${_sources})
  add_library(cablerobot::${layer} ALIAS cablerobot_${layer})
  # The layer's own include directory: cablerobot/<layer> -> cpp/include/cablerobot/<layer>.
  set(_include ${CABLEROBOT_LAYER_INCLUDE_ROOT}/${layer}/include)
  file(MAKE_DIRECTORY ${_include}/cablerobot ${CMAKE_CURRENT_SOURCE_DIR}/include/cablerobot/${layer})
  if(NOT EXISTS ${_include}/cablerobot/${layer})
    file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/include/cablerobot/${layer}
         ${_include}/cablerobot/${layer} SYMBOLIC)
  endif()
  target_include_directories(cablerobot_${layer} PUBLIC $<BUILD_INTERFACE:${_include}>)
  target_link_libraries(cablerobot_${layer}
    PUBLIC Eigen3::Eigen $<BUILD_INTERFACE:cablerobot_build_flags>
    PRIVATE $<BUILD_INTERFACE:cablerobot_warnings>)
  foreach(dependency IN LISTS CABLEROBOT_LAYER_DEPENDS_${layer})
    target_link_libraries(cablerobot_${layer} PUBLIC cablerobot_${dependency})
  endforeach()
endforeach()

# Third-party libraries per layer (private: no layer's headers include them).
target_link_libraries(cablerobot_model PRIVATE tomlplusplus::tomlplusplus)
target_link_libraries(cablerobot_solvers PRIVATE LAPACK::LAPACK)
target_link_libraries(cablerobot_simulation
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared
          tomlplusplus::tomlplusplus)
set(CABLEROBOT_PRIVATE_LIBRARIES tomlplusplus::tomlplusplus LAPACK::LAPACK
    SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
    SUNDIALS::sunlinsoldense_shared)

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

# The umbrella of the build tree: every layer (executables, benchmarks, the Python module).
add_library(cablerobot INTERFACE)
target_link_libraries(cablerobot INTERFACE cablerobot_realtime cablerobot_analysis)

# The installable libraries: all layers in one archive (libcablerobot.a) and one shared library
# (libcablerobot.so), made of the layers' objects (compiled once). Installed and exported as
# cablerobot::static and cablerobot::shared (cmake/CablerobotInstall.cmake).
if(NOT DEFINED SKBUILD)
  set(_objects "")
  foreach(layer IN LISTS CABLEROBOT_LAYERS)
    list(APPEND _objects $<TARGET_OBJECTS:cablerobot_${layer}>)
  endforeach()
  add_library(cablerobot_static STATIC ${_objects})
  add_library(cablerobot_shared SHARED ${_objects})
  foreach(kind static shared)
    set_target_properties(cablerobot_${kind} PROPERTIES OUTPUT_NAME cablerobot EXPORT_NAME ${kind})
    target_include_directories(cablerobot_${kind} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
    target_link_libraries(cablerobot_${kind} PUBLIC Eigen3::Eigen
                          PRIVATE ${CABLEROBOT_PRIVATE_LIBRARIES})
  endforeach()
  # 0.x: every minor version may change the ABI.
  set_target_properties(cablerobot_shared PROPERTIES VERSION ${PROJECT_VERSION}
                        SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
endif()

if(CABLEROBOT_BUILD_APPS)
  file(GLOB CABLEROBOT_APPS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
  set(CABLEROBOT_APP_TARGETS "")
  foreach(app_source IN LISTS CABLEROBOT_APPS)
    get_filename_component(app_name ${app_source} NAME_WE)
    string(REPLACE "_" "-" app_target ${app_name})
    add_executable(${app_target} ${app_source})
    target_link_libraries(${app_target} PRIVATE cablerobot cablerobot_warnings)
    list(APPEND CABLEROBOT_APP_TARGETS ${app_target})
  endforeach()
  set(CABLEROBOT_APP_TARGETS ${CABLEROBOT_APP_TARGETS} PARENT_SCOPE)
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

set(CABLEROBOT_LAYERS ${CABLEROBOT_LAYERS} PARENT_SCOPE)
foreach(layer IN LISTS CABLEROBOT_LAYERS)
  set(CABLEROBOT_LAYER_DEPENDS_${layer} ${CABLEROBOT_LAYER_DEPENDS_${layer}} PARENT_SCOPE)
endforeach()
