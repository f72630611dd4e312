# The `hdmnet` command-line tool: one file per subcommand.
add_library(hdmnet_cli_commands STATIC
  cli_util.cpp
  cmd_info.cpp
  cmd_convert.cpp
  cmd_demo.cpp
)
target_link_libraries(hdmnet_cli_commands PUBLIC hdmnet_core CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(hdmnet_cli_commands PRIVATE ${HDMNET_WARNINGS})

add_executable(hdmnet main.cpp)
target_link_libraries(hdmnet PRIVATE hdmnet_cli_commands)
target_compile_options(hdmnet PRIVATE ${HDMNET_WARNINGS})
