# Everything but main.cpp is a library, so tests can call the trainer, generator and commands directly.
file(GLOB GXL_APP_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM GXL_APP_SRC ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(gxl_apps STATIC ${GXL_APP_SRC})
target_link_libraries(gxl_apps PUBLIC gxl_metrics gxl_nn gxl_data gxl_core PRIVATE PkgConfig::CAIRO)
target_compile_definitions(gxl_apps PRIVATE GXL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(gesturexl main.cpp)
target_link_libraries(gesturexl PRIVATE gxl_apps)
