# hdmnet_model: the HDMNet network on LibTorch, the only target that links it.
add_library(hdmnet_model
  options.cpp
  ops/sampling.cpp
  ops/cpu/sampling_cpu.cpp
  ops/knn.cpp
  ops/cpu/knn_cpu.cpp
  ops/gather.cpp
  ops/interpolate.cpp
  ops/kabsch.cpp
  ops/max_over.cpp
  ops/pointwise_conv.cpp
  ops/batch_norm_relu.cpp
  ops/attention_pool.cpp
  ops/pairwise_distance.cpp
  modules/shared_mlp.cpp
  modules/keypoint_detector.cpp
  modules/descriptor.cpp
  modules/feature_pyramid.cpp
  modules/soft_matching.cpp
  modules/coarse_registration.cpp
  modules/fine_registration.cpp
  hdmnet.cpp
  losses.cpp
  checkpoint.cpp
  pickle_check.cpp
  hdmnet_registration.cpp
  runtime.cpp
  model_methods.cpp
)
# OpenMP: at::parallel_for is a header template; without -fopenmp in our own files it silently runs serially.
find_package(OpenMP REQUIRED)
target_link_libraries(hdmnet_model PUBLIC hdmnet_io hdmnet_registration ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
target_compile_options(hdmnet_model PRIVATE ${HDMNET_WARNINGS})
# libzip reads a checkpoint whole before LibTorch does (src/model/pickle_check.h). The train-only build may lack it
# (a GPU machine without Debian's packages): it then checks the pickles through LibTorch's own zip reader.
if(TARGET PkgConfig::LIBZIP)
  target_link_libraries(hdmnet_model PRIVATE PkgConfig::LIBZIP)
  target_compile_definitions(hdmnet_model PRIVATE HDMNET_HAVE_LIBZIP=1)
else()
  message(STATUS "hdmnet: libzip not found: checkpoints are checked through LibTorch's zip reader")
  target_compile_definitions(hdmnet_model PRIVATE HDMNET_HAVE_LIBZIP=0)
endif()
# LibTorch's headers dominate compile time (~15 s a file): parse them once.
target_precompile_headers(hdmnet_model PRIVATE <torch/torch.h>)
