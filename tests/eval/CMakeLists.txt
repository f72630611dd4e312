hdmnet_add_test(test_eval SOURCES test_records.cpp test_evaluate.cpp test_refined_method.cpp LIBS hdmnet_eval hdmnet_methods hdmnet_classical nlohmann_json::nlohmann_json)

# The CLI as a user runs it.
hdmnet_add_test(test_eval_cli SOURCES test_eval_cli.cpp LIBS hdmnet_io hdmnet_eval hdmnet_model hdmnet_methods nlohmann_json::nlohmann_json)
target_compile_definitions(test_eval_cli PRIVATE HDMNET_CLI="$<TARGET_FILE:hdmnet>" HDMNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_eval_cli hdmnet)
