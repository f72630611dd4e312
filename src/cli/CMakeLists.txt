# The `hdmnet` command-line tool: one file per subcommand.
add_library(hdmnet_cli_commands STATIC
  cli_util.cpp
  cmd_info.cpp
  cmd_convert.cpp
  cmd_demo.cpp
  cmd_register.cpp
  cmd_train.cpp
  cmd_simulate.cpp
  cmd_pairs.cpp
  cmd_eval.cpp
  cmd_visualize.cpp
  figures.cpp
  net_runner.cpp
)
target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_core hdmnet_model hdmnet_train CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_eval)
target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_sim hdmnet_data hdmnet_classical hdmnet_viz)
target_compile_options(hdmnet_cli_commands PRIVATE ${HDMNET_WARNINGS})

add_executable(hdmnet main.cpp)
target_link_libraries(hdmnet PRIVATE hdmnet_cli_commands)
target_compile_options(hdmnet PRIVATE ${HDMNET_WARNINGS})
