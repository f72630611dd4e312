# hdmnet_methods: every method of this build by name (default_method_registry): the classical ones from
# hdmnet_classical, HDMNet from hdmnet_model. Front ends (CLI, Python) link this; the evaluator does not.
# robust_registration.cpp: the robust mode (hdmnet_robust), HDMNet with the classical RANSAC as its fallback.
# verification.cpp: the check after every HDMNet estimate (the valid flag's geometry).
add_library(hdmnet_methods default_registry.cpp robust_registration.cpp verification.cpp)
target_link_libraries(hdmnet_methods PUBLIC hdmnet_registration hdmnet_model)
if(TARGET hdmnet_classical)
  target_link_libraries(hdmnet_methods PRIVATE hdmnet_classical)
  target_compile_definitions(hdmnet_methods PRIVATE HDMNET_WITH_CLASSICAL=1)
else()
  target_compile_definitions(hdmnet_methods PRIVATE HDMNET_WITH_CLASSICAL=0)
endif()
target_compile_options(hdmnet_methods PRIVATE ${HDMNET_WARNINGS})
