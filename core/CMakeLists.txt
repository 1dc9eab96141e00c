file(GLOB GXL_CORE_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gxl_core STATIC ${GXL_CORE_SRC})
target_include_directories(gxl_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gxl_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json PkgConfig::LIBZIP)
