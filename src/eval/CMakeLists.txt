# hdmnet_eval: the evaluation harness (pairs.csv, summary.json, Table 1, Fig. 3) and merging. It runs whatever
# registry it is given (include/hdmnet/registration/method_registry.h) and knows no method: it links neither Open3D nor
# LibTorch (checked at the end of the top-level CMakeLists.txt).
add_library(hdmnet_eval
  records.cpp
  calibration.cpp
  flag_report.cpp
  evaluate.cpp
  run_evaluation.cpp
)
target_link_libraries(hdmnet_eval
  PUBLIC hdmnet_io hdmnet_registration hdmnet_data
  PRIVATE hdmnet_viz nlohmann_json::nlohmann_json)
target_compile_options(hdmnet_eval PRIVATE ${HDMNET_WARNINGS})
