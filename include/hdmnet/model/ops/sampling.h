// Farthest point sampling and its weighted variant (docs/design/model.md "WFPS"), batched.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// FPS: xyz [B, N, 3] float -> indices [B, M] int64. Starts at index 0; each step picks the point farthest (squared
/// L2) from the set picked so far. Not differentiable (indices).
torch::Tensor farthest_point_sample(const torch::Tensor& xyz, int64_t m);

/// WFPS: as FPS with d[k] = min(d[k], w_k * |x_k - x_last|^2), w = 1 / (sigma + 1e-5) divided by its mean, so
/// points with a low uncertainty sigma are preferred. sigma [B, N].
torch::Tensor weighted_farthest_point_sample(const torch::Tensor& xyz, const torch::Tensor& sigma, int64_t m);

namespace cpu {
torch::Tensor farthest_point_sample(const torch::Tensor& xyz, const torch::Tensor& weights, int64_t m);
}  // namespace cpu

}  // namespace hdmnet::model::ops
