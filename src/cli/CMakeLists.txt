# The `hdmnet` command-line tool: one file per subcommand. The training-only build (HDMNET_TRAIN_ONLY) keeps the
# commands that need nothing but the core, the data, the network and the trainer.
set(HDMNET_CLI_SOURCES cli_util.cpp cmd_info.cpp cmd_convert.cpp cmd_register.cpp cmd_train.cpp cmd_curves.cpp)
if(NOT HDMNET_TRAIN_ONLY)
  list(APPEND HDMNET_CLI_SOURCES cmd_demo.cpp cmd_simulate.cpp cmd_pairs.cpp cmd_eval.cpp cmd_calibrate.cpp cmd_verification.cpp cmd_visualize.cpp
       figures.cpp)
endif()
add_library(hdmnet_cli_commands STATIC ${HDMNET_CLI_SOURCES})
target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_io hdmnet_registration hdmnet_data hdmnet_model hdmnet_methods hdmnet_train CLI11::CLI11
                      nlohmann_json::nlohmann_json)
if(HDMNET_TRAIN_ONLY)
  target_compile_definitions(hdmnet_cli_commands PUBLIC HDMNET_TRAIN_ONLY=1)
else()
  target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_eval hdmnet_sim hdmnet_classical hdmnet_viz)
endif()
target_compile_options(hdmnet_cli_commands PRIVATE ${HDMNET_WARNINGS})

# The source revision `hdmnet --version` prints, refreshed on every build (cmake/hdmnetRevision.cmake).
set(HDMNET_REVISION_HEADER ${PROJECT_BINARY_DIR}/generated/cli/hdmnet_revision.h)
add_custom_target(hdmnet_revision
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${HDMNET_REVISION_HEADER} -P
                          ${PROJECT_SOURCE_DIR}/cmake/hdmnetRevision.cmake
                  BYPRODUCTS ${HDMNET_REVISION_HEADER}
                  COMMENT "Source revision for hdmnet --version")
add_executable(hdmnet main.cpp)
add_dependencies(hdmnet hdmnet_revision)
target_include_directories(hdmnet PRIVATE ${PROJECT_BINARY_DIR}/generated/cli)
target_link_libraries(hdmnet PRIVATE hdmnet_cli_commands)
target_compile_options(hdmnet PRIVATE ${HDMNET_WARNINGS})
