// Descriptor of one pyramid layer (docs/design/model.md "Descriptor"), reusing the detector's kNN groups and attentive
// map.
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/shared_mlp.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

class DescriptorImpl : public torch::nn::Module {
 public:
  DescriptorImpl(const PyramidLayerOptions& layer, int in_features);
  /// grouped [B, C_in + 4, M, k], the detector's embedding E [B, C, M, k] and attention a [B, M, k] ->
  /// descriptors [B, D, M] (non-negative, not normalised).
  torch::Tensor forward(const torch::Tensor& grouped, const torch::Tensor& embedding, const torch::Tensor& attention);

 private:
  SharedMLP grouping_{nullptr};
  // The MLP over [max_k(x1), x1, E * a] (3C channels): its first layer is applied piecewise (see forward), the
  // rest is a plain SharedMLP.
  torch::nn::Conv1d first_{nullptr};
  torch::nn::BatchNorm1d first_norm_{nullptr};
  SharedMLP rest_{nullptr};
};
TORCH_MODULE(Descriptor);

}  // namespace hdmnet::model
