#include "hdmnet/model/ops/pairwise_distance.h"

#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

struct PairwiseDistances : torch::autograd::Function<PairwiseDistances> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& a, const torch::Tensor& b) {
    auto d = torch::cdist(a, b, 2.0, /*compute_mode=donot_use_mm_for_euclid_dist*/ 2);
    ctx->save_for_backward({a, b, d});
    return d;
  }
  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    // Centred on b's mean (the distances do not change): a * rowsum(w) - w b cancels terms of the size of |a|, so
    // coordinates far from the origin would lose the precision of a short difference.
    const auto centre = saved[1].mean(1, /*keepdim=*/true);
    const auto a = saved[0] - centre, b = saved[1] - centre;
    const auto& d = saved[2];
    const auto w = torch::where(d > 0, grad[0] / d, torch::zeros_like(d));  // [B, M, N]
    torch::Tensor grad_a, grad_b;                                           // undefined: no gradient wanted
    if (ctx->needs_input_grad(0)) grad_a = a * w.sum(2, true) - torch::bmm(w, b);
    if (ctx->needs_input_grad(1)) grad_b = b * w.sum(1).unsqueeze(-1) - torch::bmm(w.transpose(1, 2), a);
    return {grad_a, grad_b};
  }
};
}  // namespace

torch::Tensor pairwise_distances(const torch::Tensor& a, const torch::Tensor& b) {
  TORCH_CHECK(a.dim() == 3 && b.dim() == 3 && a.size(0) == b.size(0) && a.size(2) == b.size(2),
              "pairwise_distances: expected [B, M, C] and [B, N, C], got ", a.sizes(), " and ", b.sizes());
  // With no gradient wanted (validation, inference), cdist alone: the Function would save its inputs for nothing.
  if (!(torch::GradMode::is_enabled() && (a.requires_grad() || b.requires_grad())))
    return torch::cdist(a, b, 2.0, /*compute_mode=donot_use_mm_for_euclid_dist*/ 2);
  return PairwiseDistances::apply(a, b);
}

}  // namespace hdmnet::model::ops
