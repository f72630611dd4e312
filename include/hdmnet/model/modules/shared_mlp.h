// Shared MLP = a stack of 1x1 convolutions over [B, C, ...], run on the flattened trailing dims: as Conv1d in training
// (measured on this project's 2-core CPU, ~5x faster than one mm over the points-by-channels matrix, docs/model.md
// "Conventions"), and at inference as pointwise_conv below (one channels-by-points product per cloud).
#pragma once

#include <torch/torch.h>

#include <vector>

namespace hdmnet::model {

struct SharedMLPOptions {
  int in_channels = 0;
  std::vector<int> widths;
  bool bias = false;               ///< pyramid MLPs: no bias; heads: biased
  bool norm_and_relu_last = true;  ///< false for a head's last layer (plain conv)
};

class SharedMLPImpl : public torch::nn::Module {
 public:
  explicit SharedMLPImpl(const SharedMLPOptions& options);
  /// x [B, C_in, d1, d2, ...] -> [B, C_out, d1, d2, ...]. In eval mode each BatchNorm is folded into its conv
  /// (one pass over the activations instead of three).
  torch::Tensor forward(const torch::Tensor& x);
  int out_channels() const { return out_channels_; }

 private:
  std::vector<torch::nn::Conv1d> convs_;
  std::vector<torch::nn::BatchNorm1d> norms_;  ///< norms_[i] follows convs_[i]; empty module for a plain last conv
  int out_channels_ = 0;
};
TORCH_MODULE(SharedMLP);

/// A 1x1 convolution, x [B, C_in, N] -> [B, C_out, N] with weight [C_out, C_in, 1] and an optional bias [C_out]. With
/// autograd off, at least as many clouds as threads (and two) and few output channels it runs as one BLAS product per
/// cloud, a cloud per thread:
/// measured on this project's 2-core CPU, LibTorch's oneDNN path is 1.2-1.8x slower than that for the pyramid's narrow
/// layers (<= 64 channels out over 8k-65k positions) and slightly faster for wider ones (docs/model.md "Performance").
/// Same result to rounding.
torch::Tensor pointwise_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias = {});

/// The single conv equivalent to `norm(conv(x))` with the norm's running statistics (inference): (weight, bias).
std::pair<torch::Tensor, torch::Tensor> fold_batch_norm(torch::nn::Conv1d& conv, torch::nn::BatchNorm1d& norm);

}  // namespace hdmnet::model
