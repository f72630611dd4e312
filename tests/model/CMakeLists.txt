# The network: ops against slow references, losses by hand, the modules, an overfit test.
hdmnet_add_test(test_model
  SOURCES test_ops.cpp test_losses.cpp test_hdmnet.cpp test_overfit.cpp test_registration_details.cpp
    test_checkpoint_damage.cpp
  LIBS hdmnet_model PkgConfig::LIBZIP)
target_precompile_headers(test_model PRIVATE <torch/torch.h>)
