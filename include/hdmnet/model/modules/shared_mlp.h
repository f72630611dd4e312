// Shared MLP = a stack of 1x1 convolutions over [B, C, ...]. Run as Conv1d on the flattened trailing dims: measured
// on this project's 2-core CPU, conv1d beats mm ~5x for these shapes (HDMNET_SPEC.md conventions).
#pragma once

#include <torch/torch.h>

#include <vector>

namespace hdmnet::model {

struct SharedMLPOptions {
  int in_channels = 0;
  std::vector<int> widths;
  bool bias = false;             ///< pyramid MLPs: no bias; heads: biased
  bool norm_and_relu_last = true;  ///< false for a head's last layer (plain conv)
};

class SharedMLPImpl : public torch::nn::Module {
 public:
  explicit SharedMLPImpl(const SharedMLPOptions& options);
  /// x [B, C_in, d1, d2, ...] -> [B, C_out, d1, d2, ...].
  torch::Tensor forward(const torch::Tensor& x);
  int out_channels() const { return out_channels_; }

 private:
  torch::nn::Sequential layers_;
  int out_channels_ = 0;
};
TORCH_MODULE(SharedMLP);

}  // namespace hdmnet::model
