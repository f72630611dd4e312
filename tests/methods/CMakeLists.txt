# The methods layer: the robust mode against known transforms on simulated scans, with the shipped model.
hdmnet_add_test(test_methods SOURCES test_robust.cpp
  LIBS hdmnet_methods hdmnet_classical hdmnet_eval hdmnet_sim hdmnet_data)
target_compile_definitions(test_methods PRIVATE HDMNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
