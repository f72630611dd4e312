#include "hdmnet/model/modules/shared_mlp.h"

#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>

#include <algorithm>

namespace hdmnet::model {

std::pair<torch::Tensor, torch::Tensor> fold_batch_norm(torch::nn::Conv1d& conv, torch::nn::BatchNorm1d& norm) {
  // BN(conv(x)) = scale * (W x + b - mean) + beta with scale = gamma / sqrt(var + eps).
  const auto scale = norm->weight / (norm->running_var + norm->options.eps()).sqrt();
  auto b = norm->bias - norm->running_mean * scale;
  if (conv->bias.defined()) b = b + conv->bias * scale;
  return {conv->weight * scale.view({-1, 1, 1}), b};
}

torch::Tensor pointwise_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  constexpr int64_t kMaxBlasOutChannels = 64;
  // Two clouds on two threads (this project's 2-core machine); with more threads than clouds oneDNN's threaded
  // convolution is left to use them.
  const bool blas = !torch::GradMode::is_enabled() && x.device().is_cpu() && x.scalar_type() == torch::kFloat &&
                    weight.scalar_type() == torch::kFloat && x.dim() == 3 && weight.dim() == 3 && weight.size(2) == 1 &&
                    weight.size(0) <= kMaxBlasOutChannels && x.size(0) >= std::max(2, at::get_num_threads());
  if (!blas) return torch::conv1d(x, weight, bias);
  const auto W = weight.squeeze(2);  // a view; may be a column slice of a wider weight (the descriptor)
  const auto X = x.contiguous();
  auto out = torch::empty({X.size(0), W.size(0), X.size(2)}, X.options());
  // One cloud per thread, each product single-threaded (as LibTorch's own non-oneDNN convolution does): for these
  // narrow products a threaded BLAS call costs more in synchronisation than it gains.
  const at::ThreadLocalState caller;  // inference mode and grad mode do not pass to OpenMP's threads by themselves
  at::parallel_for(0, X.size(0), 1, [&](int64_t begin, int64_t end) {
    const at::ThreadLocalStateGuard same_mode(caller);
    for (int64_t b = begin; b < end; ++b) {
      auto y = out[b];
      if (bias.defined())
        torch::addmm_out(y, bias.view({-1, 1}), W, X[b]);
      else
        torch::mm_out(y, W, X[b]);
    }
  });
  return out;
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
      y = is_training() ? conv->forward(y) : pointwise_conv(y, conv->weight, conv->bias);
    } else if (is_training()) {
      y = norm->forward(conv->forward(y)).relu_();  // in place: BatchNorm's backward needs its input, not its output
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
