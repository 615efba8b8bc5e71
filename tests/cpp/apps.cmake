# Tests of the standalone executable cablerobot-run (included from tests/cpp/CMakeLists.txt):
# test_executable runs the built executable (its path compiled in) on the test data; two
# plain ctest entries check the exit status of --help and of a call without arguments.
if(TARGET cablerobot-run AND TARGET test_executable)
  add_dependencies(test_executable cablerobot-run)
  target_compile_definitions(test_executable PRIVATE
    CABLEROBOT_RUN_PATH="$<TARGET_FILE:cablerobot-run>")
  add_test(NAME cablerobot_run.help COMMAND cablerobot-run --help)
  set_tests_properties(cablerobot_run.help PROPERTIES PASS_REGULAR_EXPRESSION "usage: cablerobot-run")
  add_test(NAME cablerobot_run.without_arguments_fails COMMAND cablerobot-run)
  set_tests_properties(cablerobot_run.without_arguments_fails PROPERTIES WILL_FAIL TRUE)
endif()
