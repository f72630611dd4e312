// Grouping / gather: per-batch indexing of point sets, differentiable with respect to the values.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// values [B, N, C], idx [B, ...] int64 in [0, N) -> [B, ..., C]; the gradient scatters back into values.
torch::Tensor gather_points(const torch::Tensor& values, const torch::Tensor& idx);

/// Channels-first variant: values [B, C, N], idx [B, ...] -> [B, C, ...].
torch::Tensor gather_channels(const torch::Tensor& values, const torch::Tensor& idx);

}  // namespace hdmnet::model::ops
