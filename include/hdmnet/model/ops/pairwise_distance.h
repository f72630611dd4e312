// Euclidean distances between two batched point or descriptor sets, for the losses.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// a [B, M, C], b [B, N, C] -> [B, M, N], |a_i - b_j|. Forward: cdist's own kernel on exact differences (the
/// |a|^2 + |b|^2 - 2ab expansion loses precision, and a clean gradient, near zero distance), without the [B, M, N, C]
/// tensor of differences. Backward: d|a_i - b_j| / da_i = (a_i - b_j) / |a_i - b_j|, so with w = grad / distance the
/// gradients are two batched products, a * rowsum(w) - w b and b * colsum(w) - w^T a (cdist's own backward loops
/// over the pairs: 2-4x slower on the losses' sizes). Zero gradient where a distance is zero, as cdist's.
torch::Tensor pairwise_distances(const torch::Tensor& a, const torch::Tensor& b);

}  // namespace hdmnet::model::ops
