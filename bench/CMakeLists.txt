find_package(benchmark REQUIRED)
file(GLOB GXL_BENCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(f ${GXL_BENCH_SRC})
  get_filename_component(name ${f} NAME_WE)
  add_executable(${name} ${f})
  target_link_libraries(${name} PRIVATE gxl_nn gxl_data gxl_core benchmark::benchmark)
endforeach()
target_link_libraries(bench_evaluate PRIVATE gxl_metrics)
target_compile_definitions(bench_evaluate PRIVATE GXL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The C++ side of bench/compare (a plain executable, not Google Benchmark).
add_executable(gxl_perf ${CMAKE_CURRENT_SOURCE_DIR}/gxl_perf.cpp)
target_link_libraries(gxl_perf PRIVATE gxl_nn gxl_data gxl_core)

# learning_check: trains on the synthetic dyadic set and measures each dependency (docs/learning.md).
add_executable(learning_check ${CMAKE_CURRENT_SOURCE_DIR}/learning_check.cpp)
target_link_libraries(learning_check PRIVATE gxl_apps)
