# hdmnet_viz: line and scatter plots as PNG / SVG on Cairo (recall curves, training curves, bird's-eye views).
# Cairo is PRIVATE: no public header includes it.
if(HDMNET_TRAIN_ONLY)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(CAIRO QUIET IMPORTED_TARGET GLOBAL cairo)
  endif()
  if(NOT TARGET PkgConfig::CAIRO)
    message(STATUS "hdmnet: no Cairo: training curves are not drawn (they stay in train_log.jsonl)")
    return()
  endif()
else()
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)
endif()

add_library(hdmnet_viz plot.cpp registration_figures.cpp)
target_link_libraries(hdmnet_viz PUBLIC hdmnet_io hdmnet_registration PRIVATE PkgConfig::CAIRO)
target_compile_options(hdmnet_viz PRIVATE ${HDMNET_WARNINGS})
