#include "hdmnet/model/ops/knn.h"

#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {
void check(const torch::Tensor& query, const torch::Tensor& ref, int64_t k, const char* op) {
  TORCH_CHECK(query.dim() == 3 && ref.dim() == 3, op, ": query and ref should be [B, M, C] and [B, N, C], got ",
              query.sizes(), " and ", ref.sizes());
  TORCH_CHECK(query.size(0) == ref.size(0) && query.size(2) == ref.size(2), op,
              ": batch and channel sizes must match, got ", query.sizes(), " and ", ref.sizes());
  TORCH_CHECK(k > 0 && k <= ref.size(1), op, ": k = ", k, " but the reference set has ", ref.size(1), " points");
}
}  // namespace

torch::Tensor squared_distances(const torch::Tensor& query, const torch::Tensor& ref) {
  const auto qq = query.pow(2).sum(-1, true);       // [B, M, 1]
  const auto rr = ref.pow(2).sum(-1).unsqueeze(1);  // [B, 1, N]
  return (qq + rr - 2.0 * torch::bmm(query, ref.transpose(1, 2))).clamp_min(0.0);
}

std::pair<torch::Tensor, torch::Tensor> knn_brute_force(const torch::Tensor& query, const torch::Tensor& ref,
                                                        int64_t k) {
  check(query, ref, k, "knn_brute_force");
  torch::NoGradGuard no_grad;
  const auto d = squared_distances(query.detach(), ref.detach());
  auto [values, indices] = torch::topk(d, k, /*dim=*/-1, /*largest=*/false, /*sorted=*/true);
  return {values, indices};
}

std::pair<torch::Tensor, torch::Tensor> knn_kdtree(const torch::Tensor& query, const torch::Tensor& ref, int64_t k) {
  check(query, ref, k, "knn_kdtree");
  TORCH_CHECK(query.size(2) == 3, "knn_kdtree: xyz only (C = 3), got C = ", query.size(2));
  const auto q = query.detach().to(torch::kCPU, torch::kFloat).contiguous();
  const auto r = ref.detach().to(torch::kCPU, torch::kFloat).contiguous();
  auto [d, idx] = cpu::knn_kdtree(q, r, k);
  return {d.to(query.device()), idx.to(query.device())};
}

std::pair<torch::Tensor, torch::Tensor> knn(const torch::Tensor& query, const torch::Tensor& ref, int64_t k) {
  // Brute force costs M * N; a tree pays off once the reference set is large (layer-1 grouping: 1024 x 16384).
  if (query.device().is_cpu() && query.size(2) == 3 && ref.size(1) >= 4096) return knn_kdtree(query, ref, k);
  return knn_brute_force(query, ref, k);
}

}  // namespace hdmnet::model::ops
