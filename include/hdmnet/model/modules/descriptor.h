// Descriptor of one pyramid layer (HDMNET_SPEC.md s2), reusing the detector's kNN groups and attentive map.
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/shared_mlp.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

class DescriptorImpl : public torch::nn::Module {
 public:
  DescriptorImpl(const PyramidLayerOptions& layer, int in_features);
  /// grouped [B, C_in + 4, M, k], attentive_map [B, C, M, k] -> descriptors [B, D, M] (non-negative, not normalised).
  torch::Tensor forward(const torch::Tensor& grouped, const torch::Tensor& attentive_map);

 private:
  SharedMLP grouping_{nullptr};
  SharedMLP mlp_{nullptr};
};
TORCH_MODULE(Descriptor);

}  // namespace hdmnet::model
