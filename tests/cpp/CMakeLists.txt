# C++ tests (GoogleTest from Debian's libgtest-dev), mirroring cpp/src: one executable per
# tests/cpp/<layer>/test_<unit>.cpp, every test case registered with ctest. A test links only
# its layer's target (plus the fixture layers below), so a test of a lower layer cannot
# quietly use a higher one.
find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

# Layers whose tests drive them with another layer's inputs: the control tests take their
# desired motions from the paper path and time their calls with the monitors (simulation);
# the simulation tests check the DLCC of a fast path against the closed-form capacity
# (analysis).
set(CABLEROBOT_TEST_FIXTURES_control cablerobot_simulation)
set(CABLEROBOT_TEST_FIXTURES_simulation cablerobot_analysis)

file(GLOB_RECURSE CABLEROBOT_TEST_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(test_source IN LISTS CABLEROBOT_TEST_SOURCES)
  get_filename_component(test_name ${test_source} NAME_WE)
  get_filename_component(test_dir ${test_source} DIRECTORY)
  get_filename_component(test_layer ${test_dir} NAME)
  if(test_layer IN_LIST CABLEROBOT_LAYERS)
    set(test_libraries cablerobot_${test_layer} ${CABLEROBOT_TEST_FIXTURES_${test_layer}})
  else()
    set(test_libraries cablerobot)  # tests of the whole (apps, end-to-end)
  endif()
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE ${test_libraries} GTest::gtest_main)
  # benchmarks/cpp: the random test problems the solver tests share with the benchmarks.
  target_include_directories(${test_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                             ${PROJECT_SOURCE_DIR}/benchmarks/cpp)
  # The data folder, relative to the tests' working directory (this binary directory: ctest's
  # WORKING_DIRECTORY below, scripts/arm64.sh and scripts/mutation.py run them there too): a
  # definition on the command line is part of the compiler cache's key, which CCACHE_BASEDIR
  # does not make relative, so an absolute path would leave these test objects of every other
  # clone (the mutation run's scratch tree, CI's clone) a cache miss.
  file(STRINGS ${test_source} _uses_data REGEX "CABLEROBOT_TEST_DATA_DIR" LIMIT_COUNT 1)
  if(_uses_data)
    file(RELATIVE_PATH _data ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/data)
    target_compile_definitions(${test_name} PRIVATE CABLEROBOT_TEST_DATA_DIR="${_data}")
  endif()
  gtest_discover_tests(${test_name} DISCOVERY_MODE PRE_TEST
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()
include(${CMAKE_CURRENT_SOURCE_DIR}/apps.cmake)      # tests of cpp/apps (cablerobot-run, ...)
include(${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)  # includes against the layering fail
