#include "hdmnet/model/losses.h"

#include <torch/torch.h>

#include <cmath>

#include "hdmnet/model/ops/pairwise_distance.h"

namespace hdmnet::model {

namespace {
torch::Tensor apply(const torch::Tensor& xyz, const torch::Tensor& R, const torch::Tensor& t) {
  return torch::matmul(xyz, R.transpose(1, 2)) + t.unsqueeze(1);
}
}  // namespace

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
                                         const torch::Tensor& R_gt, const torch::Tensor& t_gt) {
  const auto d = ops::pairwise_distances(apply(src_xyz, R_gt, t_gt), tgt_xyz);  // [B, M, N]
  auto term = [](const torch::Tensor& dist, const torch::Tensor& sigma_a, const torch::Tensor& sigma_b) {
    auto [d_min, j] = dist.min(-1);  // nearest neighbour of each point
    const auto sigma_bar = (sigma_a + torch::gather(sigma_b, 1, j)) / 2.0;
    return (sigma_bar.log() + d_min / sigma_bar).mean();
  };
  return term(d, src_sigma, tgt_sigma) + term(d.transpose(1, 2), tgt_sigma, src_sigma);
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
                                          double temperature) {
  torch::Tensor d_xyz;
  {
    torch::NoGradGuard no_grad;  // which pairs are positives comes from the ground truth, not from the network
    d_xyz = ops::pairwise_distances(apply(src_xyz.detach(), R_gt, t_gt), tgt_xyz.detach());  // [B, M, N]
  }
  const auto logits = -ops::pairwise_distances(src_desc.transpose(1, 2), tgt_desc.transpose(1, 2)) / temperature;
  auto direction = [&](const torch::Tensor& dist, const torch::Tensor& lg) {
    auto [d_min, j] = dist.min(-1);  // [B, M]: each keypoint's nearest counterpart
    const auto valid = (d_min < radius_m).to(lg.scalar_type());
    const auto nll = -torch::gather(torch::log_softmax(lg, -1), -1, j.unsqueeze(-1)).squeeze(-1);
    return std::make_pair((nll * valid).sum(), valid.sum());
  };
  const auto [a, na] = direction(d_xyz, logits);
  const auto [b, nb] = direction(d_xyz.transpose(1, 2), logits.transpose(1, 2));
  return (a + b) / (na + nb).clamp_min(1.0);
}

torch::Tensor contrastive_descriptor_loss(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                                          const torch::Tensor& t_gt, double radius_m, double temperature) {
  auto sum = torch::zeros({}, R_gt.options());
  for (std::size_t l = 0; l < 3; ++l)
    sum = sum + contrastive_descriptor_loss(s[l].keypoints, s[l].descriptors, t[l].keypoints, t[l].descriptors, R_gt,
                                            t_gt, radius_m, temperature);
  return sum;
}

torch::Tensor probabilistic_chamfer_loss(const PyramidOutput& s, const PyramidOutput& t, const torch::Tensor& R_gt,
                                         const torch::Tensor& t_gt) {
  auto sum = torch::zeros({}, R_gt.options());
  for (std::size_t l = 0; l < 3; ++l)
    sum = sum + probabilistic_chamfer_loss(s[l].keypoints, s[l].sigma, t[l].keypoints, t[l].sigma, R_gt, t_gt);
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
