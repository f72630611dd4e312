#include "hdmnet/model/ops/interpolate.h"

#include <torch/torch.h>

#include "hdmnet/model/ops/gather.h"
#include "hdmnet/model/ops/knn.h"

namespace hdmnet::model::ops {

torch::Tensor idw_interpolate(const torch::Tensor& query_xyz, const torch::Tensor& ref_xyz, const torch::Tensor& values,
                              int64_t k) {
  TORCH_CHECK(values.dim() == 3 && values.size(0) == ref_xyz.size(0) && values.size(1) == ref_xyz.size(1),
              "idw_interpolate: values should be [B, N, C] matching ref_xyz ", ref_xyz.sizes(), ", got ",
              values.sizes());
  auto [sq_dist, idx] = knn(query_xyz, ref_xyz, k);
  // Decision (docs/design/model.md "Decisions where the paper is silent"): w = 1 / distance with the distance floored
  // at 1e-8.
  const auto w = 1.0 / sq_dist.sqrt().clamp_min(1e-8);  // [B, M, k]
  const auto norm = w / w.sum(-1, true);
  return (gather_points(values, idx) * norm.unsqueeze(-1)).sum(2);  // [B, M, C]
}

}  // namespace hdmnet::model::ops
