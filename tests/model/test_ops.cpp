// Every op against a slow reference, and finite-difference gradient checks in double precision.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>

#include "hdmnet/model/ops/attention_pool.h"
#include "hdmnet/model/ops/batch_norm_relu.h"
#include "hdmnet/model/ops/gather.h"
#include "hdmnet/model/ops/interpolate.h"
#include "hdmnet/model/ops/kabsch.h"
#include "hdmnet/model/ops/knn.h"
#include "hdmnet/model/ops/max_over.h"
#include "hdmnet/model/ops/pairwise_distance.h"
#include "hdmnet/model/ops/pointwise_conv.h"
#include "hdmnet/model/ops/sampling.h"
#include "model_test_util.h"

using namespace hdmnet::model;
using hdmnet::model::test::finite_difference_check;

namespace {
// Reference FPS: the loop of docs/design/model.md "WFPS" written plainly, in double.
std::vector<int64_t> reference_fps(const torch::Tensor& xyz, const torch::Tensor& w, int64_t m) {
  const int64_t n = xyz.size(0);
  auto x = xyz.to(torch::kDouble);
  std::vector<double> d(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  std::vector<int64_t> out = {0};
  while (static_cast<int64_t>(out.size()) < m) {
    const int64_t last = out.back();
    int64_t best = 0;
    double best_d = -1;
    for (int64_t k = 0; k < n; ++k) {
      double dist = (x[k] - x[last]).pow(2).sum().item<double>();
      if (w.defined()) dist *= w[k].item<double>();
      d[static_cast<std::size_t>(k)] = std::min(d[static_cast<std::size_t>(k)], dist);
      if (d[static_cast<std::size_t>(k)] > best_d) {
        best_d = d[static_cast<std::size_t>(k)];
        best = k;
      }
    }
    out.push_back(best);
  }
  return out;
}
std::vector<int64_t> to_vec(const torch::Tensor& t) {
  auto c = t.contiguous();
  return std::vector<int64_t>(c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + c.numel());
}
}  // namespace

TEST(Ops, FarthestPointSampleMatchesReference) {
  torch::manual_seed(1);
  const auto xyz = torch::randn({2, 300, 3}) * 10;
  const auto idx = ops::farthest_point_sample(xyz, 40);
  ASSERT_EQ(idx.sizes(), (std::vector<int64_t>{2, 40}));
  for (int b = 0; b < 2; ++b) EXPECT_EQ(to_vec(idx[b]), reference_fps(xyz[b], torch::Tensor(), 40));
  EXPECT_EQ(idx[0][0].item<int64_t>(), 0);
}

TEST(Ops, WeightedFarthestPointSampleMatchesReference) {
  torch::manual_seed(2);
  const auto xyz = torch::randn({2, 200, 3}) * 5;
  const auto sigma = torch::rand({2, 200}) * 2 + 0.01;
  const auto idx = ops::weighted_farthest_point_sample(xyz, sigma, 30);
  for (int b = 0; b < 2; ++b) {
    auto w = 1.0 / (sigma[b] + 1e-5);
    w = w / w.mean();
    EXPECT_EQ(to_vec(idx[b]), reference_fps(xyz[b], w, 30));
  }
  // Uncertain points are avoided: make half the points very uncertain and check few of them are picked.
  auto s2 = torch::full({1, 200}, 0.05);
  s2.slice(1, 100).fill_(50.0);
  const auto picked = to_vec(ops::weighted_farthest_point_sample(xyz.slice(0, 0, 1), s2, 30)[0]);
  int uncertain = 0;
  for (auto i : picked) uncertain += i >= 100 ? 1 : 0;
  EXPECT_LT(uncertain, 5);
}

TEST(Ops, KnnBruteForceKdTreeAndNaiveAgree) {
  torch::manual_seed(3);
  const auto ref = torch::randn({2, 5000, 3}) * 20;
  const auto query = torch::randn({2, 100, 3}) * 20;
  auto [d1, i1] = ops::knn_brute_force(query, ref, 16);
  auto [d2, i2] = ops::knn_kdtree(query, ref, 16);
  // Naive: full distance matrix and a sort.
  const auto full = (query.unsqueeze(2) - ref.unsqueeze(1)).pow(2).sum(-1);
  auto [d3, i3] = full.sort(-1);
  EXPECT_TRUE(torch::allclose(d1, d3.slice(-1, 0, 16), 1e-3, 1e-2));
  EXPECT_TRUE(torch::allclose(d2, d3.slice(-1, 0, 16), 1e-4, 1e-3));
  // Indices agree wherever distances are not tied.
  EXPECT_GT(i2.eq(i3.slice(-1, 0, 16)).to(torch::kFloat).mean().item<float>(), 0.999f);
  EXPECT_GT(i1.eq(i2).to(torch::kFloat).mean().item<float>(), 0.99f);
  // The query itself comes first when it is a reference point.
  auto [ds, is] = ops::knn(ref.slice(1, 0, 10), ref, 4);
  EXPECT_TRUE(is.select(2, 0).eq(torch::arange(10).unsqueeze(0)).all().item<bool>());
  EXPECT_THROW(ops::knn_brute_force(query, ref, 5001), c10::Error);
}

TEST(Ops, KnnInDescriptorSpace) {
  torch::manual_seed(4);
  const auto ref = torch::rand({1, 50, 256});
  const auto query = ref.slice(1, 10, 20) + 1e-4 * torch::randn({1, 10, 256});
  auto [d, i] = ops::knn_brute_force(query, ref, 3);
  EXPECT_TRUE(i.select(2, 0).eq(torch::arange(10, 20).unsqueeze(0)).all().item<bool>());
}

TEST(Ops, GatherMatchesLoopsAndPassesGradients) {
  torch::manual_seed(5);
  const auto values = torch::randn({2, 7, 4}, torch::requires_grad());
  const auto idx = torch::randint(0, 7, {2, 3, 5}, torch::kLong);
  const auto g = ops::gather_points(values, idx);
  ASSERT_EQ(g.sizes(), (std::vector<int64_t>{2, 3, 5, 4}));
  for (int b = 0; b < 2; ++b)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 5; ++j) EXPECT_TRUE(torch::equal(g[b][i][j], values[b][idx[b][i][j].item<int64_t>()]));
  g.sum().backward();
  // Each value's gradient counts how often it was picked.
  auto counts = torch::zeros({2, 7});
  for (int b = 0; b < 2; ++b)
    for (int64_t v : to_vec(idx[b].flatten())) counts[b][v] += 1;
  EXPECT_TRUE(torch::allclose(values.grad(), counts.unsqueeze(-1).expand({2, 7, 4})));
  const auto gc = ops::gather_channels(values.detach().transpose(1, 2), idx);
  EXPECT_TRUE(torch::equal(gc, g.detach().permute({0, 3, 1, 2})));
}

TEST(Ops, MaxOverMatchesLoopsAndAmaxsGradientBehindAReLU) {
  torch::manual_seed(7);
  const auto pre = torch::randn({2, 3, 4, 5});
  for (const int64_t dim : {1, -1}) {
    const auto x = pre.relu();                 // about half zeros: ties wherever a whole slice is <= 0
    auto expected = x.select(dim, 0).clone();  // reference: a loop over the reduced dimension
    for (int64_t i = 1; i < x.size(dim); ++i) expected = torch::maximum(expected, x.select(dim, i));
    {
      const torch::NoGradGuard no_grad;
      EXPECT_TRUE(torch::equal(ops::max_over(x, dim), expected));
    }
    // Through a ReLU, as the network uses it: the same gradient as amax's own backward, ties included.
    const auto upstream = torch::randn(expected.sizes());
    const auto ours = pre.clone().requires_grad_(true), ref = pre.clone().requires_grad_(true);
    const auto y = ops::max_over(ours.relu(), dim);
    EXPECT_TRUE(torch::equal(y, expected));
    y.backward(upstream);
    ref.relu().amax(dim).backward(upstream);
    EXPECT_TRUE(torch::allclose(ours.grad(), ref.grad()));
    // keepdim keeps the reduced dimension as 1.
    EXPECT_TRUE(torch::equal(ops::max_over(x, dim, true), x.amax(dim, true)));
  }
  // Positive ties (a cloud padded with repeated points groups identical neighbours): split as amax splits them.
  const auto base = torch::randn({2, 3, 4, 1}).abs() + 0.5;
  const auto tied = torch::cat({base, base, base * 0.5, base}, -1);  // the maximum three times over k
  const auto upstream = torch::randn({2, 3, 4});
  const auto ours = tied.clone().requires_grad_(true), ref = tied.clone().requires_grad_(true);
  ops::max_over(ours, -1).backward(upstream);
  ref.amax(-1).backward(upstream);
  EXPECT_TRUE(torch::allclose(ours.grad(), ref.grad()));
  EXPECT_TRUE(torch::allclose(ours.grad().select(-1, 0), upstream / 3));
}

TEST(Ops, MaxOverGradientMatchesFiniteDifferences) {
  torch::manual_seed(9);
  const auto x = torch::randn({2, 3, 6}, torch::kDouble);  // no ties
  EXPECT_TRUE(finite_difference_check([](const torch::Tensor& v) { return ops::max_over(v, -1); }, x));
  EXPECT_TRUE(finite_difference_check([](const torch::Tensor& v) { return ops::max_over(v, 1, true); }, x));
}

TEST(Ops, PairwiseDistancesMatchLoopsAndCdistsGradient) {
  torch::manual_seed(8);
  auto a = torch::randn({2, 5, 4}), b = torch::randn({2, 6, 4});
  b[1][2] = a[1][3];  // one zero distance: its gradient is zero, as cdist's
  const auto d = ops::pairwise_distances(a, b);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{2, 5, 6}));
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 6; ++j) EXPECT_NEAR(d[k][i][j].item<float>(), (a[k][i] - b[k][j]).norm().item<float>(), 1e-6);
  EXPECT_EQ(d[1][3][2].item<float>(), 0.f);
  // The gradient against cdist's own backward (an independent implementation), the upstream gradient random.
  const auto upstream = torch::randn({2, 5, 6});
  const auto ours_a = a.clone().requires_grad_(true), ours_b = b.clone().requires_grad_(true);
  ops::pairwise_distances(ours_a, ours_b).backward(upstream);
  // The same forward with and without a gradient wanted (cdist alone in the second case).
  EXPECT_TRUE(torch::equal(ops::pairwise_distances(ours_a, ours_b).detach(), d));
  const auto ref_a = a.clone().requires_grad_(true), ref_b = b.clone().requires_grad_(true);
  torch::cdist(ref_a, ref_b).backward(upstream);
  EXPECT_TRUE(torch::allclose(ours_a.grad(), ref_a.grad(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(ours_b.grad(), ref_b.grad(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::isfinite(ours_a.grad()).all().item<bool>());
  // Far from the origin (coordinates of 100 m, differences of millimetres) the gradient stays as precise as
  // cdist's, which forms each difference directly (uncentred products would be off by about 0.02 here).
  const auto far_a = (a * 0.001 + 100).requires_grad_(true), far_b = (b * 0.001 + 100).requires_grad_(true);
  ops::pairwise_distances(far_a, far_b).backward(upstream);
  const auto ref_far_a = (a * 0.001 + 100).requires_grad_(true);
  torch::cdist(ref_far_a, (b * 0.001 + 100)).backward(upstream);
  EXPECT_TRUE(torch::allclose(far_a.grad(), ref_far_a.grad(), 1e-3, 1e-3))
      << (far_a.grad() - ref_far_a.grad()).abs().max().item<float>();
  // Only one side learning (the losses' detached targets).
  const auto only_a = a.clone().requires_grad_(true);
  ops::pairwise_distances(only_a, b).backward(upstream);
  EXPECT_TRUE(torch::allclose(only_a.grad(), ref_a.grad(), 1e-5, 1e-5));
}

TEST(Ops, PairwiseDistanceGradientMatchesFiniteDifferences) {
  torch::manual_seed(9);
  const auto a = torch::randn({2, 4, 3}, torch::kDouble), b = torch::randn({2, 5, 3}, torch::kDouble);
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::pairwise_distances(v, b); }, a));
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::pairwise_distances(a, v); }, b));
}

TEST(Ops, InverseDistanceInterpolationByHand) {
  // Query at the origin; three references at distances 1, 2, 4 with values 1, 2, 3 (and a far fourth):
  // weights 1, 1/2, 1/4 -> (1 + 1 + 0.75) / 1.75 = 1.5714...
  const auto ref = torch::tensor({1.f, 0.f, 0.f, 0.f, 2.f, 0.f, 0.f, 0.f, 4.f, 100.f, 0.f, 0.f}).view({1, 4, 3});
  const auto values = torch::tensor({1.f, 2.f, 3.f, 50.f}).view({1, 4, 1});
  const auto q = torch::zeros({1, 1, 3});
  EXPECT_NEAR(ops::idw_interpolate(q, ref, values, 3).item<float>(), 2.75f / 1.75f, 1e-6);
  // On a reference point the floored distance makes its value dominate.
  EXPECT_NEAR(ops::idw_interpolate(ref.slice(1, 0, 1), ref, values, 3).item<float>(), 1.f, 1e-6);
}

TEST(Ops, InterpolationGradientMatchesFiniteDifferences) {
  torch::manual_seed(6);
  const auto ref = torch::randn({1, 20, 3}, torch::kDouble);
  const auto q = torch::randn({1, 8, 3}, torch::kDouble);
  const auto values = torch::randn({1, 20, 2}, torch::kDouble);
  EXPECT_TRUE(
      finite_difference_check([&](const torch::Tensor& v) { return ops::idw_interpolate(q, ref, v, 3); }, values));
}

TEST(Ops, KabschRecoversExactTransformsInABatch) {
  torch::manual_seed(7);
  const int64_t B = 16;
  const auto R = hdmnet::model::test::random_rotations(B);
  const auto t = torch::randn({B, 3}, torch::kDouble) * 10;
  const auto x = torch::randn({B, 100, 3}, torch::kDouble) * 20;
  const auto y = torch::matmul(x, R.transpose(1, 2)) + t.unsqueeze(1);
  const auto w = torch::rand({B, 100}, torch::kDouble) + 0.1;
  auto [R_hat, t_hat] = ops::weighted_kabsch(x, y, w);
  EXPECT_LT((R_hat - R).abs().max().item<double>(), 1e-9);
  EXPECT_LT((t_hat - t).abs().max().item<double>(), 1e-8);
  // Float inputs are solved in double and returned as float.
  auto [Rf, tf] = ops::weighted_kabsch(x.to(torch::kFloat), y.to(torch::kFloat), w.to(torch::kFloat));
  EXPECT_EQ(Rf.scalar_type(), torch::kFloat);
  EXPECT_LT((Rf.to(torch::kDouble) - R).abs().max().item<double>(), 1e-4);
  // Proper rotations only, even from a reflection-like configuration (planar points).
  auto xp = x.clone();
  xp.select(2, 2).zero_();
  auto [Rp, tp] = ops::weighted_kabsch(xp, torch::matmul(xp, R.transpose(1, 2)) + t.unsqueeze(1), w);
  EXPECT_LT((torch::linalg_det(Rp) - 1).abs().max().item<double>(), 1e-9);
  EXPECT_LT((Rp - R).abs().max().item<double>(), 1e-8);
}

TEST(Ops, KabschWeightsIgnoreOutliers) {
  torch::manual_seed(8);
  const auto R = hdmnet::model::test::random_rotations(1);
  const auto x = torch::randn({1, 60, 3}, torch::kDouble) * 10;
  auto y = torch::matmul(x, R.transpose(1, 2));
  y.slice(1, 0, 20) += torch::randn({1, 20, 3}, torch::kDouble) * 5;  // outliers
  auto w = torch::ones({1, 60}, torch::kDouble);
  w.slice(1, 0, 20).zero_();
  auto [R_hat, t_hat] = ops::weighted_kabsch(x, y, w);
  EXPECT_LT((R_hat - R).abs().max().item<double>(), 1e-9);
}

TEST(Ops, KabschStaysFiniteForNearDegenerateWeights) {
  torch::manual_seed(9);
  const auto x = torch::randn({4, 50, 3}, torch::kDouble) * 10;
  const auto y = x + torch::tensor({1.0, 2.0, 3.0}, torch::kDouble);
  auto w = torch::full({4, 50}, 1e-12, torch::kDouble);
  w[1][3] = 1.0;                 // one dominant point: rank-0 H
  w[2][3] = 1.0, w[2][7] = 1.0;  // two points: rank-1 H, repeated zero singular values
  w[3].zero_();                  // all zero
  auto xs = x.clone().requires_grad_(true), ws = w.clone().requires_grad_(true);
  auto [R, t] = ops::weighted_kabsch(xs, y, ws);
  EXPECT_TRUE(torch::isfinite(R).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(t).all().item<bool>());
  (R.sum() + t.sum()).backward();
  EXPECT_TRUE(torch::isfinite(xs.grad()).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(ws.grad()).all().item<bool>());
  // Non-finite input falls back to the identity.
  auto bad = x.clone();
  bad[0][0][0] = std::numeric_limits<double>::quiet_NaN();
  auto [Rb, tb] = ops::weighted_kabsch(bad, y, torch::ones({4, 50}, torch::kDouble));
  EXPECT_TRUE(torch::allclose(Rb[0], torch::eye(3, torch::kDouble)));
}

TEST(Ops, KabschGradientMatchesFiniteDifferences) {
  torch::manual_seed(10);
  const auto R = hdmnet::model::test::random_rotations(2);
  const auto x = torch::randn({2, 12, 3}, torch::kDouble) * 3;
  const auto y = torch::matmul(x, R.transpose(1, 2)) + 0.3 * torch::randn({2, 12, 3}, torch::kDouble);
  const auto w = torch::rand({2, 12}, torch::kDouble) + 0.2;
  auto rt = [](const std::pair<torch::Tensor, torch::Tensor>& p) {
    return torch::cat({p.first.flatten(1), p.second}, 1);
  };
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& a) { return rt(ops::weighted_kabsch(a, y, w)); }, x));
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& a) { return rt(ops::weighted_kabsch(x, a, w)); }, y));
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& a) { return rt(ops::weighted_kabsch(x, y, a)); }, w));
}

// The training kernels against LibTorch's own modules and expressions (the references), forward and backward.
TEST(Ops, PointwiseConvMatchesConv1dAndItsGradients) {
  torch::manual_seed(21);
  const auto x0 = torch::randn({3, 5, 37}), W0 = torch::randn({7, 5, 1}), b0 = torch::randn({7});
  const auto upstream = torch::randn({3, 7, 37});
  for (const bool with_bias : {true, false}) {
    auto x = x0.clone().requires_grad_(true), W = W0.clone().requires_grad_(true), b = b0.clone().requires_grad_(true);
    auto xr = x0.clone().requires_grad_(true), Wr = W0.clone().requires_grad_(true),
         br = b0.clone().requires_grad_(true);
    const auto y = ops::pointwise_conv(x, W, with_bias ? b : torch::Tensor());
    const auto yr = torch::conv1d(xr, Wr, with_bias ? br : torch::Tensor());
    EXPECT_TRUE(torch::allclose(y, yr, 1e-5, 1e-5));
    y.backward(upstream);
    yr.backward(upstream);
    EXPECT_TRUE(torch::allclose(x.grad(), xr.grad(), 1e-4, 1e-5));
    EXPECT_TRUE(torch::allclose(W.grad(), Wr.grad(), 1e-4, 1e-4));
    if (with_bias) {
      EXPECT_TRUE(torch::allclose(b.grad(), br.grad(), 1e-4, 1e-4));
    }
  }
  // A column slice of a wider weight (the descriptor's piecewise first layer), the input taking no gradient.
  auto wide = torch::randn({7, 15, 1}).requires_grad_(true), wide_r = wide.detach().clone().requires_grad_(true);
  ops::pointwise_conv(x0, wide.slice(1, 5, 10)).backward(upstream);
  torch::conv1d(x0, wide_r.slice(1, 5, 10)).backward(upstream);
  EXPECT_TRUE(torch::allclose(wide.grad(), wide_r.grad(), 1e-4, 1e-4));
  EXPECT_TRUE(wide.grad().slice(1, 0, 5).abs().max().item<float>() == 0.f);
  const auto xd = torch::randn({2, 3, 4}, torch::kDouble), Wd = torch::randn({2, 3, 1}, torch::kDouble);
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::pointwise_conv(v, Wd); }, xd));
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::pointwise_conv(xd, v); }, Wd));
}

TEST(Ops, BatchNormReluMatchesBatchNorm1dThenReLU) {
  torch::manual_seed(22);
  // Channels far from zero mean too (the statistics must not cancel), and an upstream gradient on every output.
  const auto x0 = torch::randn({3, 6, 41}) * torch::linspace(0.1, 3, 6).view({1, 6, 1}) +
                  torch::tensor({0., 0.5, -1., 40., -3., 200.}).view({1, 6, 1});
  const auto upstream = torch::randn({3, 6, 41});
  torch::nn::BatchNorm1d ours(6), ref(6);
  {
    const torch::NoGradGuard no_grad;
    ours->weight.copy_(torch::linspace(0.5, 2, 6));
    ours->bias.copy_(torch::linspace(-0.3, 0.4, 6));
    ref->weight.copy_(ours->weight);
    ref->bias.copy_(ours->bias);
  }
  for (int step = 0; step < 2; ++step) {  // twice: the running statistics move on from the first update
    auto x = x0.clone().requires_grad_(true), xr = x0.clone().requires_grad_(true);
    const auto y = ops::batch_norm_relu(x, ours);
    const auto yr = ref->forward(xr).relu();
    EXPECT_TRUE(torch::allclose(y, yr, 1e-4, 1e-5));
    y.backward(upstream);
    yr.backward(upstream);
    EXPECT_TRUE(torch::allclose(x.grad(), xr.grad(), 1e-3, 1e-5)) << (x.grad() - xr.grad()).abs().max();
    EXPECT_TRUE(torch::allclose(ours->running_mean, ref->running_mean, 1e-5, 1e-5));
    EXPECT_TRUE(torch::allclose(ours->running_var, ref->running_var, 1e-4, 1e-5));
    EXPECT_EQ(ours->num_batches_tracked.item<int64_t>(), ref->num_batches_tracked.item<int64_t>());
  }
  EXPECT_TRUE(torch::allclose(ours->weight.grad(), ref->weight.grad(), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(ours->bias.grad(), ref->bias.grad(), 1e-4, 1e-4));
  // In eval mode (train --freeze-bn) it is the module on its running statistics, then a ReLU.
  ours->eval();
  ref->eval();
  EXPECT_TRUE(torch::allclose(ops::batch_norm_relu(x0, ours), ref->forward(x0).relu(), 1e-5, 1e-5));
  // Finite differences in double, through the batch statistics.
  torch::nn::BatchNorm1d norm(3);
  norm->to(torch::kDouble);
  const auto xd = torch::randn({2, 3, 5}, torch::kDouble) + 1;
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::batch_norm_relu(v, norm); }, xd));
}

TEST(Ops, AttentionPoolMatchesTheWeightedSumAndItsGradients) {
  torch::manual_seed(23);
  const auto E0 = torch::randn({2, 5, 70, 6}), a0 = torch::softmax(torch::randn({2, 70, 6}), -1);
  const auto upstream = torch::randn({2, 5, 70});
  auto E = E0.clone().requires_grad_(true), a = a0.clone().requires_grad_(true);
  auto Er = E0.clone().requires_grad_(true), ar = a0.clone().requires_grad_(true);
  const auto y = ops::attention_pool(E, a), yr = (Er * ar.unsqueeze(1)).sum(-1);
  EXPECT_TRUE(torch::allclose(y, yr, 1e-5, 1e-5));
  y.backward(upstream);
  yr.backward(upstream);
  EXPECT_TRUE(torch::allclose(E.grad(), Er.grad(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(a.grad(), ar.grad(), 1e-4, 1e-5));
  const auto Ed = torch::randn({2, 3, 4, 3}, torch::kDouble), ad = torch::rand({2, 4, 3}, torch::kDouble);
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::attention_pool(v, ad); }, Ed));
  EXPECT_TRUE(finite_difference_check([&](const torch::Tensor& v) { return ops::attention_pool(Ed, v); }, ad));
}
