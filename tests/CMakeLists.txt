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
  target_compile_definitions(test_apps PRIVATE GXL_BINARY="$<TARGET_FILE:gesturexl>")
  add_dependencies(test_apps gesturexl)
endif()

# The include graph follows core <- data <- nn <- metrics <- apps.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering.cmake)
