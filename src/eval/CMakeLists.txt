# hdmnet_eval: the method registry, the evaluation harness (pairs.csv, summary.json, Table 1, Fig. 3) and merging.
add_library(hdmnet_eval
  method_registry.cpp
  records.cpp
  evaluate.cpp
)
target_link_libraries(hdmnet_eval
  PUBLIC hdmnet_core hdmnet_data hdmnet_classical
  PRIVATE hdmnet_viz nlohmann_json::nlohmann_json)
target_compile_options(hdmnet_eval PRIVATE ${HDMNET_WARNINGS})

# HDMNet joins the registry when the model library is built and says it defines add_model_methods()
# (include/hdmnet/eval/method_registry.h) with, in its CMakeLists.txt:
#   set_target_properties(hdmnet_model PROPERTIES HDMNET_PROVIDES_METHODS ON)
# Only then does hdmnet_eval (and so the CLI) link hdmnet_model and LibTorch. The check runs at the end of the
# top-level CMakeLists.txt, so it does not depend on the order of the add_subdirectory() lines.
option(HDMNET_EVAL_WITH_MODEL "Let hdmnet eval run the HDMNet model when hdmnet_model provides methods" ON)
function(hdmnet_eval_link_model)
  if(HDMNET_EVAL_WITH_MODEL AND TARGET hdmnet_model)
    get_target_property(_provides hdmnet_model HDMNET_PROVIDES_METHODS)
    if(_provides)
      target_link_libraries(hdmnet_eval PUBLIC hdmnet_model)
      target_compile_definitions(hdmnet_eval PRIVATE HDMNET_WITH_MODEL=1)
      message(STATUS "hdmnet_eval: the model's methods are registered (hdmnet_model)")
    endif()
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL hdmnet_eval_link_model)
