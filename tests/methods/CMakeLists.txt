# The methods layer: the robust mode against known transforms on simulated scans, with the shipped model; the
# verification on synthetic scenes whose answers are known by hand.
hdmnet_add_test(test_methods SOURCES test_robust.cpp test_threads.cpp test_verification.cpp
  LIBS hdmnet_methods hdmnet_classical hdmnet_eval hdmnet_sim hdmnet_data)
target_compile_definitions(test_methods PRIVATE HDMNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
