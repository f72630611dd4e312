// Inverse-distance weighted kNN interpolation (paper eq. 4; PointNet++'s feature propagation).
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// values known at ref_xyz [B, N, 3] (values [B, N, C]) interpolated at query_xyz [B, M, 3] from the k nearest:
/// v = sum_j w_j v_j / sum_j w_j with w_j = 1 / max(distance_j, 1e-8). Differentiable in values.
torch::Tensor idw_interpolate(const torch::Tensor& query_xyz, const torch::Tensor& ref_xyz, const torch::Tensor& values,
                              int64_t k = 3);

}  // namespace hdmnet::model::ops
