# hdmnet_viz: line and scatter plots as PNG / SVG on Cairo (recall curves, training curves, bird's-eye views).
# Cairo is PRIVATE: no public header includes it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)

add_library(hdmnet_viz plot.cpp registration_figures.cpp)
target_link_libraries(hdmnet_viz PUBLIC hdmnet_core PRIVATE PkgConfig::CAIRO)
target_compile_options(hdmnet_viz PRIVATE ${HDMNET_WARNINGS})
