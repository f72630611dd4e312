# hdmnet_train: the three training stages, checkpoints and resume, data-parallel training over c10d Gloo.
add_library(hdmnet_train
  trainer.cpp
  train_options.cpp
  trainer_step.cpp
  trainer_checkpoint.cpp
  trainer_validation.cpp
  distributed.cpp
  training_curves.cpp
)
target_link_libraries(hdmnet_train PUBLIC hdmnet_model hdmnet_data)
if(TARGET hdmnet_viz)
  target_link_libraries(hdmnet_train PRIVATE hdmnet_viz)
  target_compile_definitions(hdmnet_train PRIVATE HDMNET_HAVE_VIZ=1)
else()
  target_compile_definitions(hdmnet_train PRIVATE HDMNET_HAVE_VIZ=0)
endif()
target_compile_options(hdmnet_train PRIVATE ${HDMNET_WARNINGS})
target_precompile_headers(hdmnet_train PRIVATE <torch/torch.h>)
