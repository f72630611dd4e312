// 1x1 convolutions over [B, C, N] as one channels-by-points BLAS product per cloud, in training and at inference.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// A 1x1 convolution, x [B, C_in, N] -> [B, C_out, N] with weight [C_out, C_in, 1] (a view such as a column slice of
/// a wider weight is fine) and an optional bias [C_out]; the same result as torch::conv1d, to rounding.
/// - With gradients wanted (CPU, float or double): its own autograd function, one product per cloud forward and two
///   backward. LibTorch's single-threaded 1x1 path (THNN's slow_conv2d, what each training rank runs) zero-fills
///   and copies around the same products (docs/experiments.md "Training throughput").
/// - Without: with at least as many clouds as threads (and two) and few output channels, one product per cloud, a
///   cloud per thread: measured on this project's 2-core CPU, LibTorch's oneDNN path is 1.2-1.8x slower than that for
///   the pyramid's narrow layers (<= 64 channels out over 8k-65k positions) and slightly faster for wider ones
///   (docs/design/model.md "Performance"). Otherwise torch::conv1d (also on a GPU).
torch::Tensor pointwise_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias = {});

}  // namespace hdmnet::model::ops
