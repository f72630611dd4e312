# hdmnet_core: what every layer shares and nothing else: hdmnet::Error, seeds and random streams, the progress bar
# and the timing helpers. Header-light, no dependencies beyond the standard library and threads.
add_library(hdmnet_core
  random.cpp
  progress.cpp
)
target_include_directories(hdmnet_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                           $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated> $<INSTALL_INTERFACE:include>)
target_link_libraries(hdmnet_core PUBLIC Threads::Threads)
target_compile_options(hdmnet_core PRIVATE ${HDMNET_WARNINGS})
