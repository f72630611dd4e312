#include "hdmnet/model/ops/gather.h"

#include <torch/torch.h>

namespace hdmnet::model::ops {

torch::Tensor gather_points(const torch::Tensor& values, const torch::Tensor& idx) {
  TORCH_CHECK(values.dim() == 3, "gather_points: values should be [B, N, C], got ", values.sizes());
  TORCH_CHECK(idx.dim() >= 2 && idx.size(0) == values.size(0),
              "gather_points: idx should be [B, ...] with B = ", values.size(0), ", got ", idx.sizes());
  TORCH_CHECK(idx.scalar_type() == torch::kLong, "gather_points: idx must be int64");
  const int64_t B = values.size(0), N = values.size(1), C = values.size(2);
  // Flatten the batch so one index_select serves every item (its backward is an index_add).
  const auto offset = torch::arange(B, idx.options()).mul_(N).view({B, 1});
  const auto flat = (idx.reshape({B, -1}) + offset).reshape({-1});
  auto out = values.reshape({B * N, C}).index_select(0, flat);
  std::vector<int64_t> shape(idx.sizes().begin(), idx.sizes().end());
  shape.push_back(C);
  return out.view(shape);
}

torch::Tensor gather_channels(const torch::Tensor& values, const torch::Tensor& idx) {
  TORCH_CHECK(values.dim() == 3, "gather_channels: values should be [B, C, N], got ", values.sizes());
  auto g = gather_points(values.transpose(1, 2), idx);  // [B, ..., C]
  const int64_t d = g.dim();
  std::vector<int64_t> perm = {0, d - 1};
  for (int64_t i = 1; i < d - 1; ++i) perm.push_back(i);
  return g.permute(perm);
}

}  // namespace hdmnet::model::ops
