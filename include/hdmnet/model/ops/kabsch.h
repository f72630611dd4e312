// Differentiable weighted Kabsch (paper eq. 1; docs/design/model.md "Weighted Kabsch"), batched, solved in double
// precision.
#pragma once

#include <torch/types.h>

#include <utility>

namespace hdmnet::model::ops {

/// source, target [B, N, 3]; weights [B, N] >= 0. Weights are normalised to sum 1 (sum floored at 1e-4); weighted
/// centroids; H = sum c_i (x_i - x_bar)(y_i - y_bar)^T = U S V^T; R = V diag(1, 1, det(V U^T)) U^T; t = y_bar - R
/// x_bar. Returns (R [B, 3, 3], t [B, 3]) in the inputs' dtype. Items whose H is not finite get the identity. Gradients
/// flow to source, target and weights through an SVD whose backward keeps 1 / (s_j^2 - s_i^2) bounded, so
/// near-degenerate weights (one or two dominant points, repeated singular values) give finite gradients.
std::pair<torch::Tensor, torch::Tensor> weighted_kabsch(const torch::Tensor& source, const torch::Tensor& target,
                                                        const torch::Tensor& weights);

/// The SVD of batched 3x3 matrices [B, 3, 3] (U, S, V, not V^T) with the bounded backward described above.
std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> safe_svd3(const torch::Tensor& H);

}  // namespace hdmnet::model::ops
