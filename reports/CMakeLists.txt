# m3p_render: pictures of episodes (cairo). Plots of result files are Python scripts beside it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)

add_library(m3p_render STATIC m3p/render/painter.cpp m3p/render/episode_renderer.cpp)
target_include_directories(m3p_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(m3p_render PUBLIC m3p_core PRIVATE PkgConfig::CAIRO)
