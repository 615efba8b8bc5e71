# The build enforces the layers (cpp/CMakeLists.txt): each tests/cpp/layering/<a>_includes_<b>.cpp
# includes a header of layer <b> and is compiled with exactly the usage requirements of layer
# <a>'s target. Each is an object library outside `all`; its ctest entry builds it:
#   - if <b> is <a> or one of <a>'s declared dependencies (transitively), it must compile;
#   - otherwise the compiler must fail to find the header of <b> (and the test checks that
#     this is the reason, so an unrelated error cannot pass for a layering check).
# Manual check: cmake --build build/cpp --target layering_control_includes_simulation
function(cablerobot_layer_closure layer out)
  set(result ${layer})
  foreach(dependency IN LISTS CABLEROBOT_LAYER_DEPENDS_${layer})
    cablerobot_layer_closure(${dependency} sub)
    list(APPEND result ${sub})
  endforeach()
  list(REMOVE_DUPLICATES result)
  set(${out} ${result} PARENT_SCOPE)
endfunction()

file(GLOB _layering_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/layering/*_includes_*.cpp)
foreach(source IN LISTS _layering_sources)
  get_filename_component(name ${source} NAME_WE)
  string(REGEX MATCH "^([a-z]+)_includes_([a-z]+)$" _ ${name})
  set(from ${CMAKE_MATCH_1})
  set(to ${CMAKE_MATCH_2})
  if(NOT from IN_LIST CABLEROBOT_LAYERS OR NOT to IN_LIST CABLEROBOT_LAYERS)
    message(FATAL_ERROR "tests/cpp/layering/${name}.cpp: expected <layer>_includes_<layer> with "
                        "layers among ${CABLEROBOT_LAYERS}")
  endif()
  add_library(layering_${name} OBJECT EXCLUDE_FROM_ALL ${source})
  target_link_libraries(layering_${name} PRIVATE cablerobot_${from})
  add_test(NAME layering.${name}
           COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target layering_${name})
  # One build at a time in the build tree.
  set_tests_properties(layering.${name} PROPERTIES RESOURCE_LOCK build_tree)
  cablerobot_layer_closure(${from} allowed)
  if(NOT to IN_LIST allowed)
    set_tests_properties(layering.${name} PROPERTIES PASS_REGULAR_EXPRESSION
      "cablerobot/${to}/[a-z_]+\\.hpp(: No such file or directory|' file not found)")
  endif()
endforeach()
