# data/ depends on core/ at most, never on nn/.
file(GLOB GXL_DATA_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gxl_data STATIC ${GXL_DATA_SRC})
target_link_libraries(gxl_data PUBLIC gxl_core PkgConfig::SNDFILE PkgConfig::SOXR)
