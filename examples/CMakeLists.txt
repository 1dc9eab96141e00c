# Teaching examples for docs/internals/: each is one short program, named after what it shows, and each runs
# as a CTest (ctest -L examples), so a change to the engine that breaks a chapter's example fails CI.
set(GXL_EXAMPLES scalar_grad mlp_sine softplus_op attention_head fk_arm)
add_custom_target(examples)
foreach(ex ${GXL_EXAMPLES})
  add_executable(example_${ex} ${ex}.cpp)
  target_link_libraries(example_${ex} PRIVATE gxl_nn)
  add_dependencies(examples example_${ex})
  if(GXL_TESTS)
    add_test(NAME example_${ex} COMMAND example_${ex})
    set_tests_properties(example_${ex} PROPERTIES LABELS examples ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 30)
  endif()
endforeach()
