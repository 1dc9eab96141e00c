# One Catch2 binary per layer of the system, so a broken area does not hide the others.
add_library(gxl_catch_main STATIC main.cpp)
target_compile_definitions(gxl_catch_main PUBLIC GXL_TESTDATA="${PROJECT_SOURCE_DIR}/testdata"
                                                 GXL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Each binary links only its own area's library (which brings the areas below it), so a test that reaches
# into a higher layer fails to link.
set(GXL_LIB_core gxl_core)
set(GXL_LIB_data gxl_data)
set(GXL_LIB_nn gxl_nn)
set(GXL_LIB_metrics gxl_metrics)
set(GXL_LIB_apps gxl_apps)
foreach(area core data nn metrics apps)
  file(GLOB src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(src)
    add_executable(test_${area} ${src})
    target_link_libraries(test_${area} PRIVATE gxl_catch_main ${GXL_LIB_${area}})
    add_test(NAME ${area} COMMAND test_${area})
    set_tests_properties(${area} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
  endif()
endforeach()

# The word-vector tests compare against libfasttext bit for bit when it is installed (test only).
pkg_check_modules(FASTTEXT IMPORTED_TARGET fasttext)
if(FASTTEXT_FOUND AND TARGET test_data)
  target_link_libraries(test_data PRIVATE PkgConfig::FASTTEXT)
  target_compile_definitions(test_data PRIVATE GXL_HAVE_LIBFASTTEXT=1)
endif()

# The apps tests run the built binary and call the apps library (trainer, generator, commands) directly.
if(TARGET test_apps)
  target_link_libraries(test_apps PRIVATE PkgConfig::CAIRO)  # the plot tests read PNGs back
  target_compile_definitions(test_apps PRIVATE GXL_BINARY="$<TARGET_FILE:gesturexl>")
  add_dependencies(test_apps gesturexl)
endif()

# The include graph follows core <- data <- nn <- metrics <- apps.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)

# Compile-fail checks: an elementwise op missing its backward or its forward must not build. Each file is
# compiled alone with the same command as a complete control op, which must build, so a failure cannot come
# from the command itself; the *_reason tests also require the failure to be the op-completeness assertion.
set(GXL_SYNTAX_ONLY ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${PROJECT_SOURCE_DIR})
add_test(NAME compile_fail_control COMMAND ${GXL_SYNTAX_ONLY} ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/unary_complete.cpp)
foreach(missing backward f)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/unary_missing_${missing}.cpp)
  add_test(NAME compile_fail_unary_missing_${missing} COMMAND ${GXL_SYNTAX_ONLY} ${src})
  set_tests_properties(compile_fail_unary_missing_${missing} PROPERTIES WILL_FAIL TRUE)
  add_test(NAME compile_fail_unary_missing_${missing}_reason COMMAND ${GXL_SYNTAX_ONLY} ${src})
  set_tests_properties(compile_fail_unary_missing_${missing}_reason PROPERTIES PASS_REGULAR_EXPRESSION
                       "an elementwise op needs name, template f\\(x\\) and template backward")
endforeach()

# Browser test of `gesturexl view`: Debian chromium, driven by playwright-core from viewer/node_modules
# (scripts/install-deps.sh installs both), opens generated pages from file://.
find_program(GXL_NODE node REQUIRED)
add_test(NAME browser_viewer
         COMMAND ${GXL_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_test.mjs $<TARGET_FILE:gesturexl>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/browser_viewer)
set_tests_properties(browser_viewer PROPERTIES TIMEOUT 900)

# The command blocks of docs/internals/ that show output are run and compared (tests/doc_blocks.py): a change
# that alters what a chapter prints fails here. They run the examples and gesturexl, so those are built first.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND GXL_EXAMPLES)
  add_test(NAME doc_blocks COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/doc_blocks.py --root
                                   ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR})
  set_tests_properties(doc_blocks PROPERTIES TIMEOUT 300)
endif()
