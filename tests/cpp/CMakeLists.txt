# C++ tests (GoogleTest from Debian's libgtest-dev), mirroring cpp/src: one executable per
# tests/cpp/<layer>/test_<unit>.cpp, every test case registered with ctest.
find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

file(GLOB_RECURSE CABLEROBOT_TEST_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(test_source IN LISTS CABLEROBOT_TEST_SOURCES)
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE cablerobot GTest::gtest_main)
  target_include_directories(${test_name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${test_name} PRIVATE
    CABLEROBOT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${test_name} DISCOVERY_MODE PRE_TEST
                       WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()
include(${CMAKE_CURRENT_SOURCE_DIR}/apps.cmake)  # tests of cpp/apps (cablerobot-run)
