hdmnet_add_test(test_train SOURCES test_train.cpp LIBS hdmnet_train hdmnet_sim)
target_precompile_headers(test_train PRIVATE <torch/torch.h>)
