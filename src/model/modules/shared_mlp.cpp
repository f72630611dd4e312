#include "hdmnet/model/modules/shared_mlp.h"

#include "hdmnet/model/ops/batch_norm_relu.h"

namespace hdmnet::model {

std::pair<torch::Tensor, torch::Tensor> fold_batch_norm(torch::nn::Conv1d& conv, torch::nn::BatchNorm1d& norm) {
  // BN(conv(x)) = scale * (W x + b - mean) + beta with scale = gamma / sqrt(var + eps).
  const auto scale = norm->weight / (norm->running_var + norm->options.eps()).sqrt();
  auto b = norm->bias - norm->running_mean * scale;
  if (conv->bias.defined()) b = b + conv->bias * scale;
  return {conv->weight * scale.view({-1, 1, 1}), b};
}

SharedMLPImpl::SharedMLPImpl(const SharedMLPOptions& o) {
  TORCH_CHECK(o.in_channels > 0 && !o.widths.empty(), "SharedMLP needs an input width and at least one layer");
  int in = o.in_channels;
  for (std::size_t i = 0; i < o.widths.size(); ++i) {
    const bool plain = i + 1 == o.widths.size() && !o.norm_and_relu_last;
    const int out = o.widths[i];
    const std::string n = std::to_string(i);
    convs_.push_back(
        register_module("conv" + n, torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, 1).bias(o.bias || plain))));
    norms_.push_back(plain ? torch::nn::BatchNorm1d(nullptr)
                           : register_module("norm" + n, torch::nn::BatchNorm1d(out)));
    in = out;
  }
  out_channels_ = in;
}

torch::Tensor SharedMLPImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() >= 3, "SharedMLP: input should be [B, C, ...], got ", x.sizes());
  const auto sizes = x.sizes().vec();
  auto y = x.reshape({sizes[0], sizes[1], -1});
  for (std::size_t i = 0; i < convs_.size(); ++i) {
    auto& conv = convs_[i];
    auto& norm = norms_[i];
    if (norm.is_empty()) {
      y = pointwise_conv(y, conv->weight, conv->bias);
    } else if (is_training()) {
      y = ops::batch_norm_relu(pointwise_conv(y, conv->weight, conv->bias), norm);
    } else {
      const auto [W, b] = fold_batch_norm(conv, norm);
      y = pointwise_conv(y, W, b).relu_();
    }
  }
  std::vector<int64_t> out_sizes = sizes;
  out_sizes[1] = out_channels_;
  return y.view(out_sizes);
}

}  // namespace hdmnet::model
