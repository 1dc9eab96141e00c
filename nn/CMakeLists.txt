file(GLOB GXL_NN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gxl_nn STATIC ${GXL_NN_SRC})
target_link_libraries(gxl_nn PUBLIC gxl_core gxl_data)
