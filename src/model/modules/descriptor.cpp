#include "hdmnet/model/modules/descriptor.h"

#include "hdmnet/model/ops/batch_norm_relu.h"
#include "hdmnet/model/ops/max_over.h"

namespace hdmnet::model {

DescriptorImpl::DescriptorImpl(const PyramidLayerOptions& layer, int in_features) {
  grouping_ = register_module("grouping", SharedMLP(SharedMLPOptions{in_features + 4, layer.grouping_mlp}));
  const int C = layer.feature_dim(), D0 = layer.descriptor_mlp.front();
  first_ = register_module("first", torch::nn::Conv1d(torch::nn::Conv1dOptions(3 * C, D0, 1).bias(false)));
  first_norm_ = register_module("first_norm", torch::nn::BatchNorm1d(D0));
  if (layer.descriptor_mlp.size() > 1)
    rest_ = register_module(
        "rest", SharedMLP(SharedMLPOptions{D0, {layer.descriptor_mlp.begin() + 1, layer.descriptor_mlp.end()}}));
}

torch::Tensor DescriptorImpl::forward(const torch::Tensor& grouped, const torch::Tensor& E, const torch::Tensor& a) {
  const auto x1 = grouping_->forward(grouped);  // [B, C, M, k]
  const int64_t B = x1.size(0), C = x1.size(1), M = x1.size(2), k = x1.size(3);
  const auto pooled = ops::max_over(x1, -1);  // [B, C, M]
  // First layer on the concatenation [max_k(x1) broadcast to k, x1, E * a] (docs/design/model.md "Descriptor"),
  // computed without building the 3C-channel tensor: W [p | x | e] applied piecewise, W_p on the M pooled columns only,
  // and W_e (E * a) = a * (W_e E) since a is one scalar per column. Exact; about half the arithmetic and memory.
  torch::Tensor W = first_->weight, bias;
  const bool fold = !is_training();
  if (fold) std::tie(W, bias) = fold_batch_norm(first_, first_norm_);
  const auto Wp = W.slice(1, 0, C), Wx = W.slice(1, C, 2 * C), We = W.slice(1, 2 * C, 3 * C);
  auto y = pointwise_conv(x1.view({B, C, M * k}), Wx);
  y.add_(pointwise_conv(E.reshape({B, C, M * k}), We).mul_(a.reshape({B, 1, M * k})));
  y = y.view({B, -1, M, k}).add_(pointwise_conv(pooled, Wp).unsqueeze(-1));
  if (fold)
    y.add_(bias.view({1, -1, 1, 1})).relu_();
  else
    y = ops::batch_norm_relu(y.view({B, y.size(1), M * k}), first_norm_).view({B, -1, M, k});
  if (!rest_.is_empty()) y = rest_->forward(y);
  return ops::max_over(y, -1);  // [B, D, M]
}

}  // namespace hdmnet::model
