# metrics/ (objective evaluation: kinematics, FGD, beat consistency) depends on core/, data/ and nn/.
file(GLOB GXL_METRICS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gxl_metrics STATIC ${GXL_METRICS_SRC})
target_link_libraries(gxl_metrics PUBLIC gxl_nn gxl_data gxl_core PkgConfig::AUBIO)
