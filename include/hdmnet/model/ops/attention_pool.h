// The detector's attentive pooling: features weighted by the attention over each keypoint's neighbours.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// E [B, C, M, k], a [B, M, k] -> [B, C, M] with out[b, c, m] = sum_j E[b, c, m, j] a[b, m, j] (docs/design/model.md
/// "Keypoint detector", step 6): `(E * a.unsqueeze(1)).sum(-1)` without the [B, C, M, k] product, forward or backward.
/// On the CPU (float, double) its own loops; elsewhere that expression.
torch::Tensor attention_pool(const torch::Tensor& E, const torch::Tensor& a);

}  // namespace hdmnet::model::ops
