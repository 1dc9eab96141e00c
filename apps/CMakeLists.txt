file(GLOB GXL_APP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(gesturexl ${GXL_APP_SRC})
target_link_libraries(gesturexl PRIVATE gxl_nn gxl_data gxl_core)
