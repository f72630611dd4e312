// Losses of docs/design/model.md "Losses" on hand-made inputs.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "hdmnet/model/losses.h"

using namespace hdmnet::model;

namespace {
torch::Tensor yaw(double a) {
  return torch::tensor({std::cos(a), -std::sin(a), 0.0, std::sin(a), std::cos(a), 0.0, 0.0, 0.0, 1.0}, torch::kDouble)
      .view({1, 3, 3});
}
}  // namespace

TEST(Losses, RegistrationLossByHand) {
  // t off by (3, 4, 0) -> 5; R off by a yaw a: |R^T R_gt - I|_F = sqrt(2 (2 - 2 cos a)^... ) computed below.
  const double a = 0.1;
  const auto R_gt = yaw(0.0), t_gt = torch::zeros({1, 3}, torch::kDouble);
  const auto R = yaw(a), t = torch::tensor({3.0, 4.0, 0.0}, torch::kDouble).view({1, 3});
  // R^T - I for a yaw has entries cos a - 1 (twice) and +-sin a: Frobenius norm sqrt(2 (1 - cos a)^2 + 2 sin^2 a).
  const double fro = std::sqrt(2 * std::pow(1 - std::cos(a), 2) + 2 * std::pow(std::sin(a), 2));
  EXPECT_NEAR(registration_loss(R, t, R_gt, t_gt, 1.8).item<double>(), 5.0 + 1.8 * fro, 1e-12);
  EXPECT_NEAR(registration_loss(R_gt, t_gt, R_gt, t_gt, 1.8).item<double>(), 0.0, 1e-12);
}

TEST(Losses, ProbabilisticChamferByHand) {
  // Two source points, two target points; ground truth = identity. Distances to the nearest: 1 and 2 both ways.
  const auto src = torch::tensor({0.0, 0.0, 0.0, 10.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto tgt = torch::tensor({1.0, 0.0, 0.0, 12.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto s_sigma = torch::tensor({0.5, 1.0}, torch::kDouble).view({1, 2});
  const auto t_sigma = torch::tensor({1.5, 3.0}, torch::kDouble).view({1, 2});
  const auto I = torch::eye(3, torch::kDouble).unsqueeze(0), z = torch::zeros({1, 3}, torch::kDouble);
  // sigma_bar = 1.0 and 2.0 for both directions (pairs 0-0 and 1-1).
  const double term = 0.5 * ((std::log(1.0) + 1.0 / 1.0) + (std::log(2.0) + 2.0 / 2.0));
  EXPECT_NEAR(probabilistic_chamfer_loss(src, s_sigma, tgt, t_sigma, I, z).item<double>(), 2 * term, 1e-9);
  // The ground truth moves the source: shifting the target by t and passing t gives the same value.
  const auto shift = torch::tensor({5.0, -1.0, 2.0}, torch::kDouble).view({1, 3});
  EXPECT_NEAR(probabilistic_chamfer_loss(src, s_sigma, tgt + shift.unsqueeze(1), t_sigma, I, shift).item<double>(),
              2 * term, 1e-9);
}

TEST(Losses, MatchingLossIsSmallForMatchingDescriptorsAndLargeOtherwise) {
  torch::manual_seed(1);
  const auto xyz = torch::randn({1, 32, 3}, torch::kDouble) * 10;
  const auto desc = torch::eye(32, torch::kDouble).unsqueeze(0) * 5;  // distinct one-hot descriptors [1, C, M]
  const auto sigma = torch::full({1, 32}, 0.5, torch::kDouble);
  const auto I = torch::eye(3, torch::kDouble).unsqueeze(0), z = torch::zeros({1, 3}, torch::kDouble);
  const double good = matching_loss(xyz, desc, sigma, xyz, desc, sigma, I, z).item<double>();
  EXPECT_LT(good, 1e-6);  // softmax over S with |d_i - d_i| = 0 picks the true point
  const auto shuffled = desc.index_select(2, torch::randperm(32));
  const double bad = matching_loss(xyz, desc, sigma, xyz, shuffled, sigma, I, z).item<double>();
  EXPECT_GT(bad, 1.0);
}

TEST(Losses, MatchingLossWeightsByHand) {
  // One source point, two targets, descriptors at distance 0 and 1 -> p = softmax(1/(1e-3 T), 1/(1.001 T)).
  const auto src = torch::zeros({1, 1, 3}, torch::kDouble);
  const auto tgt = torch::tensor({0.0, 0.0, 0.0, 2.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto d_src = torch::zeros({1, 1, 1}, torch::kDouble);
  const auto d_tgt = torch::tensor({0.0, 1.0}, torch::kDouble).view({1, 1, 2});
  const auto sigma1 = torch::full({1, 1}, 1.0, torch::kDouble), sigma2 = torch::full({1, 2}, 1.0, torch::kDouble);
  const auto I = torch::eye(3, torch::kDouble).unsqueeze(0), z = torch::zeros({1, 3}, torch::kDouble);
  const double T = 0.1;
  const double s0 = 1.0 / (1e-3 * T), s1 = 1.0 / (1.001 * T);
  const double p1 = 1.0 / (1.0 + std::exp(s0 - s1));  // weight of target 1
  // Source side: |x - y_hat| = 2 p1. Target side: one source, so x_hat_j = x = 0 for both: |y_j| = 0 and 2 -> mean 1.
  const double expected = 2 * p1 + 1.0;
  EXPECT_NEAR(matching_loss(src, d_src, sigma1, tgt, d_tgt, sigma2, I, z).item<double>(), expected, 1e-9);
}

TEST(Losses, DescriptorInlierRatioByHand) {
  // Three source keypoints, ground truth a shift by (10, 0, 0). Target keypoints: the counterparts of source 0 and 1
  // (within 1 m) and a far point; source 2 has no counterpart. Descriptors: source 0 nearest to its counterpart,
  // source 1 nearest to the far point -> 1 inlier of the 2 keypoints that have a counterpart.
  const auto src = torch::tensor({0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 20.0, 0.0}, torch::kDouble).view({1, 3, 3});
  const auto tgt = torch::tensor({10.3, 0.0, 0.0, 15.0, 0.5, 0.0, 40.0, 0.0, 0.0}, torch::kDouble).view({1, 3, 3});
  const auto R = torch::eye(3, torch::kDouble).unsqueeze(0);
  const auto t = torch::tensor({10.0, 0.0, 0.0}, torch::kDouble).view({1, 3});
  // Descriptors [1, C = 2, M = 3], one column per keypoint.
  const auto src_desc = torch::tensor({1.0, 0.0, 0.5, 0.0, 1.0, 0.5}, torch::kDouble).view({1, 2, 3});
  const auto tgt_desc = torch::tensor({1.0, 5.0, 0.0, 0.0, 5.0, 1.0}, torch::kDouble).view({1, 2, 3});
  EXPECT_DOUBLE_EQ(descriptor_inlier_ratio(src, src_desc, tgt, tgt_desc, R, t, 1.0), 0.5);
  // A radius of 0.1 m leaves no keypoint with a counterpart.
  EXPECT_TRUE(std::isnan(descriptor_inlier_ratio(src, src_desc, tgt, tgt_desc, R, t, 0.1)));
}

TEST(Losses, KeypointRepeatabilityByHand) {
  // Shift (9.6, 0, 0): source 0 lands 9.1 m from target 0 and 10.4 m from target 1; source 1 lands 0.4 m from
  // target 1 -> one of two repeats within 1 m, none within 0.3 m.
  const auto src = torch::tensor({0.0, 0.0, 0.0, 10.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto tgt = torch::tensor({0.5, 0.0, 0.0, 20.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto R = torch::eye(3, torch::kDouble).unsqueeze(0);
  const auto t = torch::tensor({9.6, 0.0, 0.0}, torch::kDouble).view({1, 3});
  EXPECT_DOUBLE_EQ(keypoint_repeatability(src, tgt, R, t, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(keypoint_repeatability(src, tgt, R, t, 0.3), 0.0);
}

TEST(Losses, ConfidentInlierRatioByHand) {
  // Identity ground truth; correspondence errors 0, 4 and 0.5 m with confidences 0.9, 0.8, 0.1: the two most
  // confident hold one inlier, all three hold two.
  RegistrationStep step;
  step.source = torch::tensor({0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0}, torch::kDouble).view({1, 3, 3});
  step.correspondence = torch::tensor({0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 2.5, 0.0, 0.0}, torch::kDouble).view({1, 3, 3});
  step.confidence = torch::tensor({0.9, 0.8, 0.1}, torch::kDouble).view({1, 3});
  const auto R = torch::eye(3, torch::kDouble).unsqueeze(0), t = torch::zeros({1, 3}, torch::kDouble);
  EXPECT_DOUBLE_EQ(confident_inlier_ratio(step, R, t, 2, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(confident_inlier_ratio(step, R, t, 3, 1.0), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(confident_inlier_ratio(step, R, t, 10, 1.0), 2.0 / 3.0);  // k capped at the keypoints
}

TEST(Losses, CorrespondenceLossByHand) {
  // Ground truth: a shift by (1, 0, 0). Source keypoints at 0, 1, 2 on x land at 1, 2, 3; the correspondences at
  // 1, 6 and 3.5 are off by 0, 4 (capped at 2) and 0.5 m: position term (0 + 2 + 0.5) / 3.
  // Confidences 0.9, 0.8, 0.1 against inlier labels 1, 0, 1: cross-entropy -(ln 0.9 + ln 0.2 + ln 0.1) / 3.
  RegistrationStep step;
  step.source = torch::tensor({0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0}, torch::kDouble).view({1, 3, 3});
  step.correspondence = torch::tensor({1.0, 0.0, 0.0, 6.0, 0.0, 0.0, 3.5, 0.0, 0.0}, torch::kDouble).view({1, 3, 3});
  step.confidence = torch::tensor({0.9, 0.8, 0.1}, torch::kDouble).view({1, 3});
  const auto R = torch::eye(3, torch::kDouble).unsqueeze(0);
  const auto t = torch::tensor({1.0, 0.0, 0.0}, torch::kDouble).view({1, 3});
  const auto c = correspondence_loss(step, R, t, 1.0, 2.0);
  EXPECT_NEAR(c.position.item<double>(), 2.5 / 3, 1e-9);
  EXPECT_NEAR(c.confidence.item<double>(), -(std::log(0.9) + std::log(0.2) + std::log(0.1)) / 3, 1e-9);
  // The capped correspondence gets no gradient; the others are pulled towards their true positions.
  step.correspondence.requires_grad_(true);
  correspondence_loss(step, R, t, 1.0, 2.0).position.backward();
  const auto g = step.correspondence.grad();
  EXPECT_EQ(g[0][1].abs().sum().item<double>(), 0.0);
  EXPECT_TRUE(torch::isfinite(g).all().item<bool>());     // also where the error is exactly 0
  EXPECT_NEAR(g[0][2][0].item<double>(), 1.0 / 3, 1e-9);  // d/dx of |x - 3| / 3 at x = 3.5
}

TEST(Losses, ContrastiveDescriptorLossByHand) {
  // Source 0 has a counterpart (target 0, 0.5 m away); source 1 and target 1 have none within 1 m and do not count.
  // Descriptors (columns) (0, 0) and (3, 4): |d_0 - d_1| = 5, so each counted keypoint's cross-entropy is
  // -log(e^0 / (e^0 + e^-5)) = log(1 + e^-5) with temperature 1.
  const auto src = torch::tensor({0.0, 0.0, 0.0, 10.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto tgt = torch::tensor({0.5, 0.0, 0.0, 30.0, 0.0, 0.0}, torch::kDouble).view({1, 2, 3});
  const auto desc = torch::tensor({0.0, 3.0, 0.0, 4.0}, torch::kDouble).view({1, 2, 2});
  const auto I = torch::eye(3, torch::kDouble).unsqueeze(0), z = torch::zeros({1, 3}, torch::kDouble);
  EXPECT_NEAR(contrastive_descriptor_loss(src, desc, tgt, desc, I, z, 1.0, 1.0).item<double>(),
              std::log(1 + std::exp(-5.0)), 1e-5);
  // Temperature 0.5 doubles the logit gap.
  EXPECT_NEAR(contrastive_descriptor_loss(src, desc, tgt, desc, I, z, 1.0, 0.5).item<double>(),
              std::log(1 + std::exp(-10.0)), 1e-5);
  // Swapped target descriptors: the true counterpart now sits 5 away, the wrong one at 0.
  const auto swapped = desc.flip({2});
  EXPECT_NEAR(contrastive_descriptor_loss(src, desc, tgt, swapped, I, z, 1.0, 1.0).item<double>(),
              5.0 + std::log(1 + std::exp(-5.0)), 1e-5);
  // No counterpart anywhere: zero, and finite gradients.
  const auto d = desc.clone().requires_grad_(true);
  const auto none = contrastive_descriptor_loss(src, d, tgt + 100.0, desc, I, z, 1.0, 1.0);
  EXPECT_EQ(none.item<double>(), 0.0);
  none.backward();
  EXPECT_TRUE(torch::isfinite(d.grad()).all().item<bool>());
}

namespace {
// The losses written as plain autograd expressions over the whole distance matrices (references for the versions in
// src/model/losses.cpp, which pick the nearest pairs first and form the contrastive gradient by hand).
torch::Tensor plain_transform(const torch::Tensor& xyz, const torch::Tensor& R, const torch::Tensor& t) {
  return torch::matmul(xyz, R.transpose(1, 2)) + t.unsqueeze(1);
}

torch::Tensor plain_chamfer(const torch::Tensor& src, const torch::Tensor& s_sigma, const torch::Tensor& tgt,
                            const torch::Tensor& t_sigma, const torch::Tensor& R, const torch::Tensor& t) {
  const auto d = (plain_transform(src, R, t).unsqueeze(2) - tgt.unsqueeze(1)).pow(2).sum(-1).sqrt();  // [B, M, N]
  auto term = [](const torch::Tensor& dist, const torch::Tensor& sa, const torch::Tensor& sb) {
    auto [d_min, j] = dist.min(-1);
    const auto sigma_bar = (sa + torch::gather(sb, 1, j)) / 2.0;
    return (sigma_bar.log() + d_min / sigma_bar).mean();
  };
  return term(d, s_sigma, t_sigma) + term(d.transpose(1, 2), t_sigma, s_sigma);
}

torch::Tensor plain_contrastive(const torch::Tensor& src, const torch::Tensor& s_desc, const torch::Tensor& tgt,
                                const torch::Tensor& t_desc, const torch::Tensor& R, const torch::Tensor& t,
                                double radius, double temperature) {
  const auto d_xyz = (plain_transform(src, R, t).unsqueeze(2) - tgt.unsqueeze(1)).pow(2).sum(-1).sqrt().detach();
  const auto logits =
      -(s_desc.transpose(1, 2).unsqueeze(2) - t_desc.transpose(1, 2).unsqueeze(1)).pow(2).sum(-1).sqrt() / temperature;
  auto direction = [&](const torch::Tensor& dist, const torch::Tensor& lg) {
    auto [d_min, j] = dist.min(-1);
    const auto valid = (d_min < radius).to(lg.scalar_type());
    const auto nll = -torch::gather(torch::log_softmax(lg, -1), -1, j.unsqueeze(-1)).squeeze(-1);
    return std::make_pair((nll * valid).sum(), valid.sum());
  };
  const auto [a, na] = direction(d_xyz, logits);
  const auto [b, nb] = direction(d_xyz.transpose(1, 2), logits.transpose(1, 2));
  return (a + b) / (na + nb).clamp_min(1.0);
}
}  // namespace

TEST(Losses, ChamferAndContrastiveEqualThePlainExpressionsAndTheirGradients) {
  torch::manual_seed(31);
  const int64_t B = 2, M = 40, N = 33, C = 6;
  const auto opts = torch::TensorOptions().dtype(torch::kDouble);
  const auto src0 = torch::randn({B, M, 3}, opts) * 3, tgt0 = torch::randn({B, N, 3}, opts) * 3;
  const auto sd0 = torch::randn({B, C, M}, opts).abs(), td0 = torch::randn({B, C, N}, opts).abs();  // no two equal
  const auto ss0 = torch::rand({B, M}, opts) + 0.1, ts0 = torch::rand({B, N}, opts) + 0.1;
  const auto R = torch::eye(3, opts).unsqueeze(0).repeat({B, 1, 1});
  const auto t = torch::randn({B, 3}, opts) * 0.2;
  auto leaf = [](const torch::Tensor& x) { return x.clone().requires_grad_(true); };
  {  // chamfer: value and gradients with respect to both clouds and both sigmas
    auto s = leaf(src0), tg = leaf(tgt0), ss = leaf(ss0), ts = leaf(ts0);
    auto s_r = leaf(src0), tg_r = leaf(tgt0), ss_r = leaf(ss0), ts_r = leaf(ts0);
    const auto ours = probabilistic_chamfer_loss(s, ss, tg, ts, R, t);
    const auto ref = plain_chamfer(s_r, ss_r, tg_r, ts_r, R, t);
    EXPECT_NEAR(ours.item<double>(), ref.item<double>(), 1e-10);
    ours.backward();
    ref.backward();
    for (auto [a, b] : {std::pair{s, s_r}, {tg, tg_r}, {ss, ss_r}, {ts, ts_r}})
      EXPECT_TRUE(torch::allclose(a.grad(), b.grad(), 1e-8, 1e-10));
  }
  for (const double temperature : {1.0, 0.3}) {  // contrastive: value and gradients with respect to both descriptors
    auto sd = leaf(sd0), td = leaf(td0), sd_r = leaf(sd0), td_r = leaf(td0);
    const auto ours = contrastive_descriptor_loss(src0, sd, tgt0, td, R, t, 1.5, temperature);
    const auto ref = plain_contrastive(src0, sd_r, tgt0, td_r, R, t, 1.5, temperature);
    EXPECT_GT(ref.item<double>(), 0.0);
    EXPECT_NEAR(ours.item<double>(), ref.item<double>(), 1e-9);
    ours.backward();
    ref.backward();
    EXPECT_TRUE(torch::allclose(sd.grad(), sd_r.grad(), 1e-6, 1e-9)) << (sd.grad() - sd_r.grad()).abs().max();
    EXPECT_TRUE(torch::allclose(td.grad(), td_r.grad(), 1e-6, 1e-9)) << (td.grad() - td_r.grad()).abs().max();
  }
  {  // The nearest pairs found once for both losses: each point's nearest by brute force, and the same two losses.
    const auto nn = ground_truth_neighbours(src0, tgt0, R, t);
    const auto moved = torch::matmul(src0, R.transpose(1, 2)) + t.unsqueeze(1);
    for (int64_t bi = 0; bi < B; ++bi)
      for (int64_t i = 0; i < M; ++i) {
        const auto d = (tgt0[bi] - moved[bi][i]).norm(2, -1);  // [N]
        EXPECT_EQ(nn.j_src[bi][i].item<int64_t>(), d.argmin().item<int64_t>());
        EXPECT_NEAR(nn.d_src[bi][i].item<double>(), d.min().item<double>(), 1e-12);
      }
    for (int64_t bi = 0; bi < B; ++bi)
      for (int64_t k = 0; k < N; ++k) {
        const auto d = (moved[bi] - tgt0[bi][k]).norm(2, -1);  // [M]
        EXPECT_EQ(nn.j_tgt[bi][k].item<int64_t>(), d.argmin().item<int64_t>());
        EXPECT_NEAR(nn.d_tgt[bi][k].item<double>(), d.min().item<double>(), 1e-12);
      }
    EXPECT_EQ(probabilistic_chamfer_loss(src0, ss0, tgt0, ts0, R, t, &nn).item<double>(),
              probabilistic_chamfer_loss(src0, ss0, tgt0, ts0, R, t).item<double>());
    EXPECT_EQ(contrastive_descriptor_loss(src0, sd0, tgt0, td0, R, t, 1.5, 0.3, &nn).item<double>(),
              contrastive_descriptor_loss(src0, sd0, tgt0, td0, R, t, 1.5, 0.3).item<double>());
    // And the pairs given are the pairs used: other neighbours give other losses.
    auto shifted = nn;
    shifted.j_src = (nn.j_src + 1) % N;
    shifted.j_tgt = (nn.j_tgt + 1) % M;
    EXPECT_NE(probabilistic_chamfer_loss(src0, ss0, tgt0, ts0, R, t, &shifted).item<double>(),
              probabilistic_chamfer_loss(src0, ss0, tgt0, ts0, R, t).item<double>());
    EXPECT_NE(contrastive_descriptor_loss(src0, sd0, tgt0, td0, R, t, 1.5, 0.3, &shifted).item<double>(),
              contrastive_descriptor_loss(src0, sd0, tgt0, td0, R, t, 1.5, 0.3).item<double>());
  }
  // No positives at all (a radius of 0): the loss is 0 with zero gradients, not NaN.
  auto sd = leaf(sd0), td = leaf(td0);
  const auto none = contrastive_descriptor_loss(src0, sd, tgt0, td, R, t, 0.0, 1.0);
  EXPECT_EQ(none.item<double>(), 0.0);
  none.backward();
  EXPECT_EQ(sd.grad().abs().max().item<double>(), 0.0);
  EXPECT_EQ(td.grad().abs().max().item<double>(), 0.0);
}
