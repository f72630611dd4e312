#include "hdmnet/model/modules/descriptor.h"

namespace hdmnet::model {

DescriptorImpl::DescriptorImpl(const PyramidLayerOptions& layer, int in_features) {
  grouping_ = register_module("grouping", SharedMLP(SharedMLPOptions{in_features + 4, layer.grouping_mlp}));
  mlp_ = register_module("mlp", SharedMLP(SharedMLPOptions{3 * layer.feature_dim(), layer.descriptor_mlp}));
}

torch::Tensor DescriptorImpl::forward(const torch::Tensor& grouped, const torch::Tensor& attentive_map) {
  const auto x1 = grouping_->forward(grouped);                                   // [B, C, M, k]
  const auto pooled = std::get<0>(x1.max(-1, true)).expand_as(x1);              // max over k, broadcast
  const auto y = mlp_->forward(torch::cat({pooled, x1, attentive_map}, 1));     // 3C -> ... -> D
  return std::get<0>(y.max(-1));                                                // [B, D, M]
}

}  // namespace hdmnet::model
