// k-nearest neighbours on tensors: squared L2, ascending, the query itself included when it is a reference point.
#pragma once

#include <torch/types.h>

#include <utility>

namespace hdmnet::model::ops {

/// Brute force for keypoint and descriptor sets: query [B, M, C], ref [B, N, C] -> (sq_dist [B, M, k],
/// idx [B, M, k] int64). Works for any C (3 for xyz, 256 for descriptors) and any device. Distances are not
/// differentiated (they select, they are not used as features).
std::pair<torch::Tensor, torch::Tensor> knn_brute_force(const torch::Tensor& query, const torch::Tensor& ref,
                                                        int64_t k);

/// A k-d tree (nanoflann) per batch item for raw clouds of 16k+ points; xyz only (C = 3), CPU.
std::pair<torch::Tensor, torch::Tensor> knn_kdtree(const torch::Tensor& query, const torch::Tensor& ref, int64_t k);

/// Picks the k-d tree for large xyz references on the CPU, brute force otherwise.
std::pair<torch::Tensor, torch::Tensor> knn(const torch::Tensor& query, const torch::Tensor& ref, int64_t k);

/// Pairwise squared L2 distances [B, M, N] (|q|^2 + |r|^2 - 2 q.r, clamped at 0).
torch::Tensor squared_distances(const torch::Tensor& query, const torch::Tensor& ref);

namespace cpu {
std::pair<torch::Tensor, torch::Tensor> knn_kdtree(const torch::Tensor& query, const torch::Tensor& ref, int64_t k);
}  // namespace cpu

}  // namespace hdmnet::model::ops
