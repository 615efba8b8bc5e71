# Tests of the standalone executable cablerobot-run (included from tests/cpp/CMakeLists.txt):
# test_executable runs the built executable (its path compiled in, relative to the tests' working
# directory: an absolute one would make the object a compiler-cache miss in every other clone) on
# the test data; two plain ctest entries check the exit status of --help and of a call without
# arguments.
if(TARGET cablerobot-run AND TARGET test_executable)
  add_dependencies(test_executable cablerobot-run)
  # (No RUNTIME_OUTPUT_DIRECTORY is set: the executable is in its directory's binary folder.)
  get_target_property(_run_dir cablerobot-run BINARY_DIR)
  file(RELATIVE_PATH _run ${CMAKE_CURRENT_BINARY_DIR} ${_run_dir}/cablerobot-run)
  target_compile_definitions(test_executable PRIVATE CABLEROBOT_RUN_PATH="${_run}")
  add_test(NAME cablerobot_run.help COMMAND cablerobot-run --help)
  set_tests_properties(cablerobot_run.help PROPERTIES PASS_REGULAR_EXPRESSION "usage: cablerobot-run")
  add_test(NAME cablerobot_run.without_arguments_fails COMMAND cablerobot-run)
  set_tests_properties(cablerobot_run.without_arguments_fails PROPERTIES WILL_FAIL TRUE)
endif()
