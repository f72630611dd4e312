#include "hdmnet/model/modules/shared_mlp.h"

namespace hdmnet::model {

SharedMLPImpl::SharedMLPImpl(const SharedMLPOptions& o) {
  TORCH_CHECK(o.in_channels > 0 && !o.widths.empty(), "SharedMLP needs an input width and at least one layer");
  int in = o.in_channels;
  for (std::size_t i = 0; i < o.widths.size(); ++i) {
    const bool last = i + 1 == o.widths.size();
    const int out = o.widths[i];
    layers_->push_back(torch::nn::Conv1d(torch::nn::Conv1dOptions(in, out, 1).bias(o.bias || (last && !o.norm_and_relu_last))));
    if (!last || o.norm_and_relu_last) {
      layers_->push_back(torch::nn::BatchNorm1d(out));
      layers_->push_back(torch::nn::ReLU(torch::nn::ReLUOptions().inplace(true)));
    }
    in = out;
  }
  out_channels_ = in;
  register_module("layers", layers_);
}

torch::Tensor SharedMLPImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() >= 3, "SharedMLP: input should be [B, C, ...], got ", x.sizes());
  const auto sizes = x.sizes().vec();
  auto y = layers_->forward(x.reshape({sizes[0], sizes[1], -1}));
  std::vector<int64_t> out_sizes = sizes;
  out_sizes[1] = out_channels_;
  return y.view(out_sizes);
}

}  // namespace hdmnet::model
