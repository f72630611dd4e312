#include "hdmnet/model/ops/kabsch.h"

#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// The smallest |s_j^2 - s_i^2| the backward divides by: repeated singular values would otherwise give inf/NaN.
constexpr double kMinGap = 1e-10;

struct SafeSvd3 : public torch::autograd::Function<SafeSvd3> {
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& H) {
    auto [U, S, Vh] = torch::linalg_svd(H, /*full_matrices=*/true);
    auto V = Vh.transpose(-2, -1).contiguous();
    ctx->save_for_backward({U, S, V});
    return {U, S, V};
  }

  // Townsend, "Differentiating the singular value decomposition" (2016), square full-rank case:
  // dA = U [ (F o (U^T gU - gU^T U)) S + diag(gS) + S (F o (V^T gV - gV^T V)) ] V^T, F_ij = 1 / (s_j^2 - s_i^2).
  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto &U = saved[0], &S = saved[1], &V = saved[2];
    const auto Ut = U.transpose(-2, -1), Vt = V.transpose(-2, -1);
    const auto S2 = S.pow(2);
    auto delta = S2.unsqueeze(-2) - S2.unsqueeze(-1);  // [i][j] = s_j^2 - s_i^2
    const auto sign = torch::where(delta >= 0, torch::ones_like(delta), -torch::ones_like(delta));
    delta = sign * delta.abs().clamp_min(kMinGap);
    auto F = 1.0 / delta;
    F = F * (1.0 - torch::eye(3, F.options())).unsqueeze(0);  // zero diagonal
    const auto Smat = torch::diag_embed(S);
    auto inner = torch::zeros_like(Smat);
    if (grads[0].defined()) {
      const auto J = torch::matmul(Ut, grads[0]);
      inner = inner + torch::matmul(F * (J - J.transpose(-2, -1)), Smat);
    }
    if (grads[1].defined()) inner = inner + torch::diag_embed(grads[1]);
    if (grads[2].defined()) {
      const auto K = torch::matmul(Vt, grads[2]);
      inner = inner + torch::matmul(Smat, F * (K - K.transpose(-2, -1)));
    }
    return {torch::nan_to_num(torch::matmul(torch::matmul(U, inner), Vt), 0.0, 0.0, 0.0)};
  }
};

}  // namespace

std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> safe_svd3(const torch::Tensor& H) {
  TORCH_CHECK(H.dim() == 3 && H.size(1) == 3 && H.size(2) == 3, "safe_svd3: H should be [B, 3, 3], got ", H.sizes());
  auto out = SafeSvd3::apply(H);
  return {out[0], out[1], out[2]};
}

std::pair<torch::Tensor, torch::Tensor> weighted_kabsch(const torch::Tensor& source, const torch::Tensor& target,
                                                        const torch::Tensor& weights) {
  TORCH_CHECK(source.dim() == 3 && source.size(2) == 3, "weighted_kabsch: source should be [B, N, 3], got ",
              source.sizes());
  TORCH_CHECK(target.sizes() == source.sizes(), "weighted_kabsch: target should be ", source.sizes(), ", got ",
              target.sizes());
  TORCH_CHECK(weights.dim() == 2 && weights.size(0) == source.size(0) && weights.size(1) == source.size(1),
              "weighted_kabsch: weights should be [B, N] = [", source.size(0), ", ", source.size(1), "], got ",
              weights.sizes());
  const auto dtype = source.scalar_type();
  const auto x = source.to(torch::kDouble), y = target.to(torch::kDouble);
  auto w = weights.to(torch::kDouble);
  // Eq. 1: confidences normalised to sum 1. The 1e-4 floor only guards an all-zero set; as a floor rather than an
  // added eps it leaves the centroids unbiased whenever the weights have any mass.
  w = w / w.sum(1, true).clamp_min(1e-4);
  const auto wu = w.unsqueeze(-1);
  const auto xbar = (wu * x).sum(1, true), ybar = (wu * y).sum(1, true);      // [B, 1, 3]
  const auto H = torch::matmul((wu * (x - xbar)).transpose(1, 2), y - ybar);  // [B, 3, 3]

  const int64_t B = source.size(0);
  const auto eye = torch::eye(3, H.options()).expand({B, 3, 3});
  const auto finite = torch::isfinite(H).flatten(1).all(1).view({B, 1, 1});
  const auto H_safe = torch::where(finite, H, eye);
  auto [U, S, V] = safe_svd3(H_safe);
  // Reflection guard: D = diag(1, 1, det(V U^T)); the sign is a constant for the gradient.
  const auto det = torch::linalg_det(torch::matmul(V, U.transpose(1, 2))).detach();
  auto D = torch::eye(3, H.options()).repeat({B, 1, 1});
  D.select(1, 2).select(1, 2).copy_(torch::where(det < 0, -torch::ones_like(det), torch::ones_like(det)));
  auto R = torch::matmul(torch::matmul(V, D), U.transpose(1, 2));
  R = torch::where(finite, R, eye);
  auto t = ybar.squeeze(1) - torch::matmul(R, xbar.transpose(1, 2)).squeeze(-1);
  t = torch::where(finite.view({B, 1}), t, torch::zeros_like(t));
  return {R.to(dtype), t.to(dtype)};
}

}  // namespace hdmnet::model::ops
