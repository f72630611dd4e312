// BatchNorm (training mode: batch statistics) followed by ReLU, in two passes forward and two backward.
#pragma once

#include <torch/nn/modules/batchnorm.h>

namespace hdmnet::model::ops {

/// relu(norm(x)) for x [B, C, N], the same as `norm->forward(x).relu_()` to rounding, running statistics and
/// num_batches_tracked updated as BatchNorm1d updates them. A training rank's BatchNorm + ReLU in LibTorch costs about
/// as much as the 1x1 convolution before it (a normalising pass, a ReLU pass, and in the backward a ReLU pass and
/// BatchNorm's two): this one reads x once for the statistics and writes the output in one more pass; its backward
/// reads the saved input and output twice, once for the two per-channel sums and once to write the gradient.
/// Used on the CPU (float, double) with the norm in training mode; otherwise it runs the norm module and a ReLU.
torch::Tensor batch_norm_relu(const torch::Tensor& x, torch::nn::BatchNorm1d& norm);

}  // namespace hdmnet::model::ops
