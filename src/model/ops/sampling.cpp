#include "hdmnet/model/ops/sampling.h"

#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {
void check_xyz(const torch::Tensor& xyz, int64_t m, const char* op) {
  TORCH_CHECK(xyz.dim() == 3 && xyz.size(2) == 3, op, ": xyz should be [B, N, 3], got ", xyz.sizes());
  TORCH_CHECK(m > 0 && m <= xyz.size(1), op, ": cannot sample ", m, " of ", xyz.size(1), " points");
}
}  // namespace

torch::Tensor farthest_point_sample(const torch::Tensor& xyz, int64_t m) {
  check_xyz(xyz, m, "farthest_point_sample");
  const auto cpu_xyz = xyz.detach().to(torch::kCPU, torch::kFloat).contiguous();
  return cpu::farthest_point_sample(cpu_xyz, torch::Tensor(), m).to(xyz.device());
}

torch::Tensor weighted_farthest_point_sample(const torch::Tensor& xyz, const torch::Tensor& sigma, int64_t m) {
  check_xyz(xyz, m, "weighted_farthest_point_sample");
  TORCH_CHECK(sigma.dim() == 2 && sigma.size(0) == xyz.size(0) && sigma.size(1) == xyz.size(1),
              "weighted_farthest_point_sample: sigma should be [B, N] = [", xyz.size(0), ", ", xyz.size(1), "], got ",
              sigma.sizes());
  auto w = 1.0 / (sigma.detach().to(torch::kCPU, torch::kFloat) + 1e-5);
  w = (w / w.mean(1, true)).contiguous();
  const auto cpu_xyz = xyz.detach().to(torch::kCPU, torch::kFloat).contiguous();
  return cpu::farthest_point_sample(cpu_xyz, w, m).to(xyz.device());
}

}  // namespace hdmnet::model::ops
