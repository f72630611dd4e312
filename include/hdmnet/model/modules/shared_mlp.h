// Shared MLP = a stack of 1x1 convolutions over [B, C, ...], run on the flattened trailing dims as ops::pointwise_conv
// (one channels-by-points product per cloud; ~5x faster on this project's 2-core CPU than one mm over the
// points-by-channels matrix, docs/design/model.md "Conventions"), each followed by BatchNorm + ReLU
// (ops::batch_norm_relu in training, folded into the conv at inference).
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/ops/pointwise_conv.h"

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

using ops::pointwise_conv;

/// The single conv equivalent to `norm(conv(x))` with the norm's running statistics (inference): (weight, bias).
std::pair<torch::Tensor, torch::Tensor> fold_batch_norm(torch::nn::Conv1d& conv, torch::nn::BatchNorm1d& norm);

}  // namespace hdmnet::model
