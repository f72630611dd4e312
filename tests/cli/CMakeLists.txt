# The CLI as a user runs it: the real binary, its output and exit codes.
hdmnet_add_test(test_cli SOURCES test_cli.cpp test_demo_cli.cpp LIBS hdmnet_io hdmnet_model)
target_compile_definitions(test_cli PRIVATE HDMNET_CLI="$<TARGET_FILE:hdmnet>" HDMNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(test_cli PRIVATE nlohmann_json::nlohmann_json)
add_dependencies(test_cli hdmnet)
