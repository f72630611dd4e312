#include "hdmnet/model/losses.h"

#include <torch/torch.h>

#include <cmath>

#include "hdmnet/model/ops/knn.h"
#include "hdmnet/model/ops/pairwise_distance.h"

namespace hdmnet::model {

namespace {
torch::Tensor apply(const torch::Tensor& xyz, const torch::Tensor& R, const torch::Tensor& t) {
  return torch::matmul(xyz, R.transpose(1, 2)) + t.unsqueeze(1);
}
// The contrastive loss's two cross-entropies over logits lg = -|d_i - d_k| / T (rows: source keypoints over the
// target's; columns: the reverse), summed over the valid rows and columns:
//   sum_i v_i (logsumexp_k lg[i, k] - lg[i, j_i]) + sum_k u_k (logsumexp_i lg[i, k] - lg[j'_k, k]).
// One Function saving the distances and the two logsumexps: its backward forms dL/dlg in a few passes over the
// [B, M, N] matrix, where autograd's log_softmax over both dimensions (one of them strided), gathers and scatters take
// many more (the largest part of a training step's losses). The descriptor distances come from one batched product,
// |a|^2 + |b|^2 - 2 a.b, as PointNet-style square_distance does.
struct ContrastiveNll : torch::autograd::Function<ContrastiveNll> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& a, const torch::Tensor& b,
                               const torch::Tensor& j_row, const torch::Tensor& v_row, const torch::Tensor& j_col,
                               const torch::Tensor& v_col, double temperature) {
    const auto d = ops::squared_distances(a, b).sqrt_();  // [B, M, N]
    const auto lg = d * (-1.0 / temperature);
    const auto lse_row = torch::logsumexp(lg, 2), lse_col = torch::logsumexp(lg, 1);  // [B, M], [B, N]
    const auto pick_row = torch::gather(lg, 2, j_row.unsqueeze(2)).squeeze(2);
    const auto pick_col = torch::gather(lg, 1, j_col.unsqueeze(1)).squeeze(1);
    ctx->save_for_backward({a, b, d, lse_row, lse_col, j_row, v_row, j_col, v_col});
    ctx->saved_data["temperature"] = temperature;
    return ((lse_row - pick_row) * v_row).sum() + ((lse_col - pick_col) * v_col).sum();
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad) {
    const auto s = ctx->get_saved_variables();
    const auto &d = s[2], &lse_row = s[3], &lse_col = s[4], &j_row = s[5], &v_row = s[6], &j_col = s[7], &v_col = s[8];
    const double T = ctx->saved_data["temperature"].toDouble();
    // dL/dlg = v_i softmax_row - v_i [k = j_i] + u_k softmax_col - u_k [i = j'_k]; an invalid row's or column's
    // softmax drops out as exp(lg - inf), with log(0) = -inf added to its logsumexp.
    const auto lg = d * (-1.0 / T);
    auto G = (lg - (lse_row - v_row.log()).unsqueeze(2)).exp_();
    G.add_((lg - (lse_col - v_col.log()).unsqueeze(1)).exp_());
    G.scatter_add_(2, j_row.unsqueeze(2), -v_row.unsqueeze(2));
    G.scatter_add_(1, j_col.unsqueeze(1), -v_col.unsqueeze(1));
    // dL/dd = -G / T; through d = |a_i - b_k|: w = dL/dd / d (0 where d = 0, as cdist's gradient), then
    // dL/da_i = sum_k w (a_i - b_k) and dL/db_k = sum_i w (b_k - a_i), centred as ops::pairwise_distances does.
    const auto w = torch::where(d > 0, G.mul_(-grad[0] / T).div_(d), torch::zeros_like(d));
    const auto centre = s[1].mean(1, /*keepdim=*/true);
    const auto a = s[0] - centre, b = s[1] - centre;
    torch::Tensor grad_a, grad_b;
    if (ctx->needs_input_grad(0)) grad_a = a * w.sum(2, true) - torch::bmm(w, b);
    if (ctx->needs_input_grad(1)) grad_b = b * w.sum(1).unsqueeze(-1) - torch::bmm(w.transpose(1, 2), a);
    return {grad_a, grad_b, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};
}  // namespace

GroundTruthNeighbours ground_truth_neighbours(const torch::Tensor& src_xyz, const torch::Tensor& tgt_xyz,
                                              const torch::Tensor& R_gt, const torch::Tensor& t_gt) {
  const torch::NoGradGuard no_grad;
  // Exact differences (cdist's own kernel): neighbours lie centimetres apart, where |a|^2 + |b|^2 - 2ab loses them.
  const auto d = ops::pairwise_distances(apply(src_xyz.detach(), R_gt, t_gt), tgt_xyz.detach());  // [B, M, N]
  auto [d_src, j_src] = d.min(2);
  auto [d_tgt, j_tgt] = d.min(1);
  return {j_src, d_src, j_tgt, d_tgt};
}

namespace {
// The pairs a caller found already, else found here (tensor handles: copying them copies no data).
GroundTruthNeighbours given_or_found(const GroundTruthNeighbours* given, const torch::Tensor& src_xyz,
                                     const torch::Tensor& tgt_xyz, const torch::Tensor& R_gt,
                                     const torch::Tensor& t_gt) {
  return given ? *given : ground_truth_neighbours(src_xyz, tgt_xyz, R_gt, t_gt);
}
}  // namespace

PyramidNeighbours ground_truth_neighbours(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                                          const torch::Tensor& t_gt) {
  PyramidNeighbours n;
  for (std::size_t l = 0; l < 3; ++l) n[l] = ground_truth_neighbours(s[l].keypoints, t[l].keypoints, R_gt, t_gt);
  return n;
}

torch::Tensor registration_loss(const torch::Tensor& R_pred, const torch::Tensor& t_pred, const torch::Tensor& R_gt,
                                const torch::Tensor& t_gt, double alpha) {
  const auto eye = torch::eye(3, R_pred.options()).unsqueeze(0);
  const auto t_err = (t_pred - t_gt).norm(2, -1);
  const auto R_err = (torch::matmul(R_pred.transpose(1, 2), R_gt) - eye).flatten(1).norm(2, -1);
  return (t_err + alpha * R_err).mean();
}

torch::Tensor registration_loss(const HDMNetOutput& out, const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                                double alpha) {
  auto sum = torch::zeros({}, R_gt.options());
  for (const auto& s : out.steps) sum = sum + registration_loss(s.R, s.t, R_gt, t_gt, alpha);
  return sum / 3.0;
}

CorrespondenceLoss correspondence_loss(const RegistrationStep& step, const torch::Tensor& R_gt,
                                       const torch::Tensor& t_gt, double inlier_m, double cap_m) {
  const auto error = (step.correspondence - apply(step.source, R_gt, t_gt)).norm(2, -1);  // [B, N]
  const auto inlier = (error.detach() < inlier_m).to(step.confidence.scalar_type());
  return {torch::clamp_max(error, cap_m).mean(),
          torch::binary_cross_entropy(step.confidence.clamp(1e-6, 1 - 1e-6), inlier)};
}

torch::Tensor probabilistic_chamfer_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_sigma,
                                         const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_sigma,
                                         const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                                         const GroundTruthNeighbours* neighbours) {
  const auto x = apply(src_xyz, R_gt, t_gt);
  // Each point's nearest neighbour from the whole [B, M, N] distance matrix without gradients, then the distance to it
  // again for that pair alone: the min's gradient reaches only the nearest pair, so this is the same loss and gradient
  // without the matrix in the backward pass.
  const auto nn = given_or_found(neighbours, src_xyz, tgt_xyz, R_gt, t_gt);
  const auto &j_src = nn.j_src, &j_tgt = nn.j_tgt;  // [B, M] into the target, [B, N] into the source
  auto term = [](const torch::Tensor& p, const torch::Tensor& q, const torch::Tensor& j, const torch::Tensor& sigma_a,
                 const torch::Tensor& sigma_b) {
    const auto nearest = torch::gather(q, 1, j.unsqueeze(-1).expand({-1, -1, 3}));
    const auto d_min = (p - nearest).norm(2, -1);
    const auto sigma_bar = (sigma_a + torch::gather(sigma_b, 1, j)) / 2.0;
    return (sigma_bar.log() + d_min / sigma_bar).mean();
  };
  return term(x, tgt_xyz, j_src, src_sigma, tgt_sigma) + term(tgt_xyz, x, j_tgt, tgt_sigma, src_sigma);
}

torch::Tensor matching_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_desc, const torch::Tensor& src_sigma,
                            const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc, const torch::Tensor& tgt_sigma,
                            const torch::Tensor& R_gt, const torch::Tensor& t_gt, const MatchingLossOptions& o) {
  const auto x = apply(src_xyz, R_gt, t_gt);
  const auto dd = ops::pairwise_distances(src_desc.transpose(1, 2), tgt_desc.transpose(1, 2));  // [B, M, N]
  const auto S = 1.0 / ((dd + 1e-3) * o.temperature);
  const auto y_hat = torch::matmul(torch::softmax(S, 2), tgt_xyz);            // [B, M, 3]
  const auto x_hat = torch::matmul(torch::softmax(S, 1).transpose(1, 2), x);  // [B, N, 3]
  auto weight = [&](const torch::Tensor& sigma) {
    auto w = (o.sigma_max - sigma.detach()).clamp_min(0.01);
    return w / w.mean(1, true);
  };
  return (weight(src_sigma) * (x - y_hat).norm(2, -1)).mean() +
         (weight(tgt_sigma) * (tgt_xyz - x_hat).norm(2, -1)).mean();
}

torch::Tensor contrastive_descriptor_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_desc,
                                          const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc,
                                          const torch::Tensor& R_gt, const torch::Tensor& t_gt, double radius_m,
                                          double temperature, const GroundTruthNeighbours* neighbours) {
  // Which pairs are positives comes from the ground truth, not from the network: each keypoint's nearest counterpart,
  // a positive when it lies within the radius.
  const auto nn = given_or_found(neighbours, src_xyz, tgt_xyz, R_gt, t_gt);
  const auto valid_src = (nn.d_src < radius_m).to(src_desc.scalar_type());
  const auto valid_tgt = (nn.d_tgt < radius_m).to(src_desc.scalar_type());
  const auto nll = ContrastiveNll::apply(src_desc.transpose(1, 2), tgt_desc.transpose(1, 2), nn.j_src, valid_src,
                                         nn.j_tgt, valid_tgt, temperature);
  return nll / (valid_src.sum() + valid_tgt.sum()).clamp_min(1.0);
}

torch::Tensor contrastive_descriptor_loss(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                                          const torch::Tensor& t_gt, double radius_m, double temperature,
                                          const PyramidNeighbours* neighbours) {
  auto sum = torch::zeros({}, R_gt.options());
  for (std::size_t l = 0; l < 3; ++l)
    sum = sum + contrastive_descriptor_loss(s[l].keypoints, s[l].descriptors, t[l].keypoints, t[l].descriptors, R_gt,
                                            t_gt, radius_m, temperature, neighbours ? &(*neighbours)[l] : nullptr);
  return sum;
}

torch::Tensor probabilistic_chamfer_loss(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                                         const torch::Tensor& t_gt, const PyramidNeighbours* neighbours) {
  auto sum = torch::zeros({}, R_gt.options());
  for (std::size_t l = 0; l < 3; ++l)
    sum = sum + probabilistic_chamfer_loss(s[l].keypoints, s[l].sigma, t[l].keypoints, t[l].sigma, R_gt, t_gt,
                                           neighbours ? &(*neighbours)[l] : nullptr);
  return sum;
}

torch::Tensor matching_loss(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                            const torch::Tensor& t_gt, const MatchingLossOptions& o) {
  auto sum = torch::zeros({}, R_gt.options());
  for (std::size_t l = 0; l < 3; ++l)
    sum = sum + matching_loss(s[l].keypoints, s[l].descriptors, s[l].sigma, t[l].keypoints, t[l].descriptors,
                              t[l].sigma, R_gt, t_gt, o);
  return sum;
}

double descriptor_inlier_ratio(const torch::Tensor& src_xyz, const torch::Tensor& src_desc,
                               const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc, const torch::Tensor& R_gt,
                               const torch::Tensor& t_gt, double radius_m) {
  torch::NoGradGuard no_grad;
  const auto x = apply(src_xyz, R_gt, t_gt);
  const auto d_xyz = ops::pairwise_distances(x, tgt_xyz);                                           // [B, M, N]
  const auto d_desc = ops::pairwise_distances(src_desc.transpose(1, 2), tgt_desc.transpose(1, 2));  // [B, M, N]
  const auto nearest = std::get<1>(d_desc.min(-1, true));                                           // [B, M, 1]
  const auto has_counterpart = std::get<0>(d_xyz.min(-1)) < radius_m;
  const auto inlier = torch::gather(d_xyz, 2, nearest).squeeze(-1) < radius_m;
  const double n = has_counterpart.sum().item<double>();
  return n > 0 ? (inlier & has_counterpart).sum().item<double>() / n : std::nan("");
}

double keypoint_repeatability(const torch::Tensor& src_xyz, const torch::Tensor& tgt_xyz, const torch::Tensor& R_gt,
                              const torch::Tensor& t_gt, double radius_m) {
  torch::NoGradGuard no_grad;
  const auto d = ops::pairwise_distances(apply(src_xyz, R_gt, t_gt), tgt_xyz);  // [B, M, N]
  return (std::get<0>(d.min(-1)) < radius_m).to(torch::kDouble).mean().item<double>();
}

double confident_inlier_ratio(const RegistrationStep& step, const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                              int64_t k, double radius_m) {
  torch::NoGradGuard no_grad;
  k = std::min<int64_t>(k, step.confidence.size(1));
  const auto top = std::get<1>(step.confidence.topk(k, 1));                               // [B, k]
  const auto error = (step.correspondence - apply(step.source, R_gt, t_gt)).norm(2, -1);  // [B, N]
  return (torch::gather(error, 1, top) < radius_m).to(torch::kDouble).mean().item<double>();
}

}  // namespace hdmnet::model
