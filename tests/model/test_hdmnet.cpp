// The network: shapes of the paper preset, gradients, ablation switches, determinism, checkpoints.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/hdmnet.h"
#include "hdmnet/model/losses.h"
#include "hdmnet/model/modules/coarse_registration.h"
#include "model_test_util.h"
#include "test_util.h"

using namespace hdmnet::model;

namespace {
HDMNetOptions tiny() { return hdmnet::model::test::tiny_options(); }
std::pair<torch::Tensor, torch::Tensor> pair(int64_t B, int64_t N, uint64_t seed) {
  torch::manual_seed(seed);
  auto src = torch::randn({B, N, 3}) * torch::tensor({20.f, 20.f, 2.f});
  auto R = hdmnet::model::test::random_rotations(B).to(torch::kFloat);
  auto tgt = torch::matmul(src, R.transpose(1, 2)) + torch::randn({B, 1, 3});
  return {src, tgt};
}
std::set<std::string> names(HDMNet& net) {
  std::set<std::string> s;
  for (const auto& p : net->named_parameters()) s.insert(p.key());
  return s;
}
// The registration modules of a network, to compose its forward pass by hand.
struct Modules {
  std::shared_ptr<CoarseRegistrationImpl> coarse;
  std::shared_ptr<FineRegistrationImpl> fine2, fine1;
};
Modules modules(HDMNet& n) {
  auto child = [&](const std::string& name) { return n->named_children()[name]; };
  return {std::dynamic_pointer_cast<CoarseRegistrationImpl>(child("coarse")),
          std::dynamic_pointer_cast<FineRegistrationImpl>(child("fine2")),
          std::dynamic_pointer_cast<FineRegistrationImpl>(child("fine1"))};
}
bool any_name_contains(const std::set<std::string>& s, const std::string& part) {
  for (const auto& n : s)
    if (n.find(part) != std::string::npos) return true;
  return false;
}
}  // namespace

TEST(HDMNet, PaperPresetShapes) {
  torch::manual_seed(0);
  HDMNet net(HDMNetOptions::paper());
  net->eval();
  auto [src, tgt] = pair(1, 16384, 1);
  torch::InferenceMode guard;
  const HDMNetOutput out = net->forward(src, tgt);
  const std::vector<int64_t> M = {1024, 512, 256}, D = {64, 128, 256};
  for (std::size_t l = 0; l < 3; ++l) {
    EXPECT_EQ(out.source[l].keypoints.sizes(), (std::vector<int64_t>{1, M[l], 3}));
    EXPECT_EQ(out.source[l].descriptors.sizes(), (std::vector<int64_t>{1, D[l], M[l]}));
    EXPECT_EQ(out.target[l].sigma.sizes(), (std::vector<int64_t>{1, M[l]}));
    EXPECT_EQ(out.steps[l].R.sizes(), (std::vector<int64_t>{1, 3, 3}));
    EXPECT_EQ(out.steps[l].confidence.sizes(), (std::vector<int64_t>{1, M[l]}));
    EXPECT_TRUE(torch::isfinite(out.steps[l].R).all().item<bool>());
    EXPECT_GT(out.source[l].sigma.min().item<float>(), 0.001f - 1e-7f);
    EXPECT_GE(out.source[l].descriptors.min().item<float>(), 0.f);  // post-ReLU
  }
  EXPECT_NEAR(torch::linalg_det(out.R()).item<float>(), 1.f, 1e-4);
}

TEST(HDMNet, EveryParameterGetsAGradient) {
  torch::manual_seed(0);
  HDMNet net(tiny());
  net->train();
  auto [src, tgt] = pair(2, 512, 2);
  const HDMNetOutput out = net->forward(src, tgt);
  const auto R_gt = torch::eye(3).unsqueeze(0).repeat({2, 1, 1});
  const auto t_gt = torch::zeros({2, 3});
  auto loss = registration_loss(out, R_gt, t_gt, 1.8) + probabilistic_chamfer_loss(out.source, out.target, R_gt, t_gt) +
              matching_loss(out.source, out.target, R_gt, t_gt);
  loss.backward();
  for (const auto& p : net->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key() << " has no gradient";
    EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.f) << p.key() << " has a zero gradient";
  }
}

TEST(HDMNet, AblationSwitchesChangeWhatTheyName) {
  const auto full = [] {
    HDMNet n(tiny());
    return names(n);
  }();
  EXPECT_TRUE(any_name_contains(full, "coarse.first"));
  EXPECT_TRUE(any_name_contains(full, "fine1.matching.mask"));

  HDMNetOptions no_dm = tiny();
  no_dm.double_matching = false;
  HDMNet a(no_dm);
  EXPECT_FALSE(any_name_contains(names(a), "coarse.first"));  // one soft matching only

  HDMNetOptions no_mask = tiny();
  no_mask.mask = false;
  HDMNet b(no_mask);
  EXPECT_FALSE(any_name_contains(names(b), ".mask."));

  // f_s and STD change the matching's input and candidate set: same weights elsewhere, different outputs.
  auto [src, tgt] = pair(1, 512, 3);
  auto run = [&](HDMNetOptions o) {
    torch::manual_seed(5);
    HDMNet n(o);
    n->eval();
    torch::NoGradGuard g;
    return n->forward(src, tgt);
  };
  const auto base = run(tiny());
  HDMNetOptions no_std = tiny();
  no_std.sparse_to_denser = false;
  const auto s = run(no_std);  // identical parameters (STD adds none), different candidates
  EXPECT_FALSE(torch::allclose(s.steps[2].correspondence, base.steps[2].correspondence));
  EXPECT_TRUE(torch::allclose(s.source[2].descriptors, base.source[2].descriptors));  // pyramid untouched

  HDMNetOptions no_fs = tiny();
  no_fs.feature_similarity = false;
  HDMNet c(no_fs);
  const auto full_net = HDMNet(tiny());
  // The first matching MLP loses the similarity input channel.
  EXPECT_EQ(c->named_parameters()["coarse.first.mlp.conv0.weight"].size(1) + 1,
            full_net->named_parameters()["coarse.first.mlp.conv0.weight"].size(1));

  HDMNetOptions hreg = tiny();
  hreg.hregnet_mode = true;
  const auto h = run(hreg);
  EXPECT_TRUE(torch::isfinite(h.R()).all().item<bool>());
}

TEST(HDMNet, SimilarityFeaturesByHand) {
  // d_i = (1, 0); candidates (1, 0), (1, 1), (0, 1): cos = 1, 1/sqrt2, 0; max = 1.
  const auto src = torch::tensor({1.f, 0.f}).view({1, 1, 2});
  const auto cand = torch::tensor({1.f, 0.f, 1.f, 1.f, 0.f, 1.f}).view({1, 1, 3, 2});
  const auto fs = feature_consistency_similarity(src, cand).flatten();
  EXPECT_NEAR(fs[0].item<float>(), 1.f, 1e-5);
  EXPECT_NEAR(fs[1].item<float>(), 1.f / std::sqrt(2.f), 1e-5);
  EXPECT_NEAR(fs[2].item<float>(), 0.f, 1e-5);
  // Bilateral: two sources (1,0), (0,1); candidates (1,0), (1,1). Source 0 picks candidate 1 (idx).
  const auto s2 = torch::tensor({1.f, 0.f, 0.f, 1.f}).view({1, 2, 2});
  const auto c2 = torch::tensor({1.f, 0.f, 1.f, 1.f}).view({1, 2, 2});
  const auto idx = torch::tensor({1L, 1L}).view({1, 2, 1});
  const auto bc = bilateral_consensus(s2, c2, idx);  // [1, 2, 1, 2]
  // Source 0 vs candidate 1: cos 1/sqrt2; row max (source 0) 1; column max (candidate 1) 1/sqrt2.
  EXPECT_NEAR(bc[0][0][0][0].item<float>(), 1.f / std::sqrt(2.f), 1e-5);
  EXPECT_NEAR(bc[0][0][0][1].item<float>(), 1.f, 1e-5);
}

TEST(HDMNet, InferenceIsDeterministicForAFixedSeed) {
  auto [src, tgt] = pair(1, 512, 4);
  auto run = [&] {
    torch::manual_seed(11);
    HDMNet n(tiny());
    n->eval();
    torch::InferenceMode g;
    const auto out = n->forward(src, tgt);
    return torch::cat({out.R().flatten(), out.t().flatten()});
  };
  EXPECT_TRUE(torch::equal(run(), run()));
}

TEST(HDMNet, WithSamplingKeepsTheWeightsAtOtherSizes) {
  torch::manual_seed(13);
  HDMNet net(tiny());
  net->eval();
  auto [src, tgt] = pair(1, 512, 5);
  // The same sizes: the copy computes exactly what the original does.
  HDMNet same = with_sampling(net, tiny());
  EXPECT_FALSE(same->is_training());
  {
    torch::InferenceMode g;
    const auto a = net->forward(src, tgt), b = same->forward(src, tgt);
    EXPECT_TRUE(torch::equal(a.R(), b.R()));
    EXPECT_TRUE(torch::equal(a.t(), b.t()));
  }
  // Twice the points and keypoints: every weight equal, the new sizes in force.
  HDMNetOptions bigger = tiny();
  bigger.num_points = 1024;
  for (auto& L : bigger.layers) L.num_keypoints *= 2;
  HDMNet big = with_sampling(net, bigger);
  EXPECT_EQ(big->options().num_points, 1024);
  const auto p0 = net->named_parameters(), p1 = big->named_parameters();
  ASSERT_EQ(p0.size(), p1.size());
  for (const auto& item : p0) EXPECT_TRUE(torch::equal(item.value(), p1[item.key()])) << item.key();
  {
    torch::InferenceMode g;
    auto [s2, t2] = pair(1, 1024, 6);
    EXPECT_EQ(big->forward(s2, t2).steps[0].source.size(1), bigger.layers[0].num_keypoints);
  }
  // A width is not a sampling size.
  HDMNetOptions wider = tiny();
  wider.coarse_width = 64;
  EXPECT_THROW(with_sampling(net, wider), hdmnet::Error);
}

TEST(HDMNet, WithArchitectureKeepsThePyramidAndStartsTheChangedPartsFresh) {
  torch::manual_seed(14);
  HDMNet net(tiny());
  // Without the mask: the fine layers' mask weights go, every other weight is carried over unchanged.
  HDMNetOptions no_mask = tiny();
  no_mask.mask = false;
  std::vector<std::string> fresh;
  HDMNet a = with_architecture(net, no_mask, &fresh);
  EXPECT_FALSE(a->options().mask);
  EXPECT_TRUE(fresh.empty()) << fresh.front();  // nothing new: the mask's weights are only dropped
  const auto p0 = net->named_parameters();
  for (const auto& item : a->named_parameters()) {
    ASSERT_NE(p0.find(item.key()), nullptr) << item.key();
    EXPECT_TRUE(torch::equal(item.value(), p0[item.key()])) << item.key();
  }
  EXPECT_LT(a->named_parameters().size(), p0.size());
  // Without f_s (eq. 2-3) the coarse matching MLP takes one input channel fewer: its first layer starts fresh, the
  // pyramid is the same.
  HDMNetOptions no_fs = tiny();
  no_fs.feature_similarity = false;
  fresh.clear();
  HDMNet b = with_architecture(net, no_fs, &fresh);
  EXPECT_FALSE(b->options().feature_similarity);
  ASSERT_FALSE(fresh.empty());
  for (const auto& name : fresh) EXPECT_EQ(name.rfind("coarse.", 0), 0u) << name;
  for (const auto& item : b->named_parameters())
    if (item.key().rfind("pyramid.", 0) == 0) {
      EXPECT_TRUE(torch::equal(item.value(), p0[item.key()])) << item.key();
    }
  // The same options: an exact copy.
  fresh.clear();
  HDMNet c = with_architecture(net, tiny(), &fresh);
  EXPECT_TRUE(fresh.empty());
  for (const auto& item : c->named_parameters()) EXPECT_TRUE(torch::equal(item.value(), p0[item.key()]));
}

TEST(HDMNet, CheckpointRoundTripAndMismatchMessage) {
  hdmnet::test::TempDir dir;
  torch::manual_seed(12);
  HDMNet net(tiny());
  net->eval();
  save_checkpoint(dir.file("m.pt"), net, {{"trained", true}, {"note", "test"}});
  CheckpointInfo info;
  HDMNet back = load_checkpoint(dir.file("m.pt"), torch::kCPU, &info);
  EXPECT_TRUE(info.trained());
  EXPECT_EQ(info.metadata["note"], "test");
  back->eval();
  auto [src, tgt] = pair(1, 512, 5);
  torch::NoGradGuard g;
  EXPECT_TRUE(torch::equal(net->forward(src, tgt).R(), back->forward(src, tgt).R()));

  HDMNetOptions other = tiny();
  other.layers[0].k = 12;
  other.mask = false;
  try {
    load_checkpoint(dir.file("m.pt"), torch::kCPU, nullptr, &other);
    FAIL() << "expected a mismatch error";
  } catch (const hdmnet::FileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("layers/0/k: 12 vs 16"), std::string::npos) << m;
    EXPECT_NE(m.find("mask: false vs true"), std::string::npos) << m;
  }
  hdmnet::test::write_bytes(dir.file("junk.pt"), "not a checkpoint");
  EXPECT_THROW(load_checkpoint(dir.file("junk.pt"), torch::kCPU), hdmnet::FileError);
  EXPECT_THROW(load_checkpoint(dir.file("none.pt"), torch::kCPU), hdmnet::FileError);
}

TEST(HDMNet, FoldedBatchNormInEvalEqualsTheUnfoldedLayers) {
  torch::manual_seed(13);
  SharedMLP mlp(SharedMLPOptions{5, {8, 6}, false, true});
  mlp->train();
  for (int i = 0; i < 3; ++i) mlp->forward(torch::randn({2, 5, 40}) * 3 + 1);  // move the running statistics
  mlp->eval();
  const auto x = torch::randn({2, 5, 7, 3});
  // Reference: conv, then BatchNorm with the running statistics, then ReLU, written out.
  auto y = x.reshape({2, 5, -1});
  auto params = mlp->named_parameters();
  auto buffers = mlp->named_buffers();
  for (int i = 0; i < 2; ++i) {
    const std::string n = std::to_string(i);
    y = torch::conv1d(y, params["conv" + n + ".weight"]);
    y = (y - buffers["norm" + n + ".running_mean"].view({1, -1, 1})) /
            (buffers["norm" + n + ".running_var"].view({1, -1, 1}) + 1e-5).sqrt() *
            params["norm" + n + ".weight"].view({1, -1, 1}) +
        params["norm" + n + ".bias"].view({1, -1, 1});
    y = torch::relu(y);
  }
  EXPECT_TRUE(torch::allclose(mlp->forward(x), y.view({2, 6, 7, 3}), 1e-5, 1e-5));
  torch::InferenceMode inference;  // autograd off, two clouds: pointwise_conv's BLAS path
  EXPECT_TRUE(torch::allclose(mlp->forward(x), y.view({2, 6, 7, 3}), 1e-5, 1e-5));
}

TEST(HDMNet, PointwiseConvWithoutAutogradEqualsLibTorchsConvolution) {
  // The BLAS path (no autograd, two or more clouds, <= 64 channels out) against torch::conv1d itself: with and without
  // a bias, a weight that is a column slice of a wider one (as the descriptor's first layer uses), a strided input,
  // under NoGradGuard and InferenceMode, and the paths it leaves to conv1d (one cloud, wide, autograd on).
  torch::manual_seed(15);
  const auto wide = torch::randn({16, 30, 1});
  const auto W = wide.slice(1, 10, 20);  // [16, 10, 1], not contiguous
  const auto b = torch::randn({16});
  const auto x = torch::randn({3, 40, 10}).transpose(1, 2);  // [3, 10, 40], not contiguous
  const auto expected = torch::conv1d(x, W, b), expected_nobias = torch::conv1d(x, W);
  {
    torch::NoGradGuard no_grad;
    EXPECT_TRUE(torch::allclose(pointwise_conv(x, W, b), expected, 1e-5, 1e-5));
    EXPECT_TRUE(torch::allclose(pointwise_conv(x, W), expected_nobias, 1e-5, 1e-5));
    EXPECT_TRUE(torch::allclose(pointwise_conv(x.slice(0, 0, 1), W, b), expected.slice(0, 0, 1), 1e-5, 1e-5));
    const auto W_wide = torch::randn({80, 10, 1});
    EXPECT_TRUE(torch::allclose(pointwise_conv(x, W_wide), torch::conv1d(x, W_wide), 1e-5, 1e-5));
  }
  {
    torch::InferenceMode inference;
    const auto xi = torch::randn({2, 10, 40});
    EXPECT_TRUE(torch::allclose(pointwise_conv(xi, W, b), torch::conv1d(xi, W, b), 1e-5, 1e-5));
  }
  const auto xg = x.detach().clone().requires_grad_(true);
  const auto yg = pointwise_conv(xg, W, b);
  EXPECT_TRUE(yg.requires_grad());  // autograd on: LibTorch's convolution, differentiable
  EXPECT_TRUE(torch::allclose(yg, expected, 1e-5, 1e-5));
}

TEST(HDMNet, DescriptorEqualsTheSpecsConcatenation) {
  // The piecewise first layer must equal the MLP applied to [max_k(x1) broadcast, x1, E * a]
  // (docs/design/model.md "Descriptor").
  torch::manual_seed(14);
  PyramidLayerOptions L{16, 8, {8, 8, 12}, {10, 14}};
  Descriptor desc(L, 5);
  const auto grouped = torch::randn({2, 9, 16, 8});
  const auto E = torch::relu(torch::randn({2, 12, 16, 8})).requires_grad_(true);
  const auto a = torch::softmax(torch::randn({2, 16, 8}), -1).requires_grad_(true);
  for (bool training : {true, false}) {
    desc->train(training);
    auto params = desc->named_parameters();
    auto children = desc->named_children();
    const auto x1 = children["grouping"]->as<SharedMLPImpl>()->forward(grouped);
    const auto cat = torch::cat({std::get<0>(x1.max(-1, true)).expand_as(x1), x1, E * a.unsqueeze(1)}, 1);
    auto y = torch::conv1d(cat.view({2, 36, -1}), params["first.weight"]);
    y = children["first_norm"]->as<torch::nn::BatchNorm1dImpl>()->forward(y).relu().view({2, 10, 16, 8});
    y = children["rest"]->as<SharedMLPImpl>()->forward(y);
    const auto expected = std::get<0>(y.max(-1));
    const auto got = desc->forward(grouped, E, a);
    EXPECT_TRUE(torch::allclose(got, expected, 1e-4, 1e-5)) << "training " << training;
    // And the same gradients with respect to the detector's E and a.
    const auto w = torch::randn_like(got);
    const auto g1 = torch::autograd::grad({(got * w).sum()}, {E, a});
    const auto g2 = torch::autograd::grad({(expected * w).sum()}, {E, a});
    EXPECT_TRUE(torch::allclose(g1[0], g2[0], 1e-4, 1e-5));
    EXPECT_TRUE(torch::allclose(g1[1], g2[1], 1e-4, 1e-5));
  }
  // Inference (autograd off, two clouds): the piecewise layer through pointwise_conv's BLAS path, on column slices of
  // the folded weight, against the concatenation through LibTorch's convolution.
  desc->eval();
  torch::Tensor expected;
  {
    torch::NoGradGuard no_grad;
    auto children = desc->named_children();
    const auto x1 = children["grouping"]->as<SharedMLPImpl>()->forward(grouped);
    const auto cat = torch::cat({std::get<0>(x1.max(-1, true)).expand_as(x1), x1, E * a.unsqueeze(1)}, 1);
    auto first = children["first"]->as<torch::nn::Conv1dImpl>();
    auto norm = children["first_norm"]->as<torch::nn::BatchNorm1dImpl>();
    auto y = torch::conv1d(cat.view({2, 36, -1}), first->weight);
    y = norm->forward(y).relu().view({2, 10, 16, 8});
    expected = std::get<0>(children["rest"]->as<SharedMLPImpl>()->forward(y).max(-1));
  }
  torch::InferenceMode inference;
  EXPECT_TRUE(torch::allclose(desc->forward(grouped, E, a), expected, 1e-4, 1e-5));
}

// Checkpoints the fuzzer found (tests/fixtures/fuzz_regressions/checkpoint/): each is refused with a FileError naming
// the file, by both readers (before: a torch::jit::ErrorReport escaped, and `hdmnet register` said "internal error").
// The pickle_* ones have a damaged length or memo index in data.pkl, on which LibTorch's unpickler allocated 1.6 and
// 16 GB; the whole-archive check before LibTorch (src/model/pickle_check.cpp) now refuses each in milliseconds (see
// test_checkpoint_damage.cpp for the pickle checks themselves, on archives whose CRCs are right).
TEST(HDMNet, DamagedCheckpointsFoundByTheFuzzerAreFileErrors) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(HDMNET_TEST_FIXTURES_DIR) / "fuzz_regressions" / "checkpoint";
  ASSERT_TRUE(fs::is_directory(dir));
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string path = entry.path().string();
    for (int reader = 0; reader < 2; ++reader) {
      try {
        if (reader == 0)
          (void)read_checkpoint_info(path);
        else
          (void)load_checkpoint(path, torch::kCPU);
        ADD_FAILURE() << path << " was read";
      } catch (const hdmnet::FileError& e) {
        EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      }
    }
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(HDMNet, FinePassesRerunLayersTwoAndOneFromTheirOwnEstimate) {
  auto [src, tgt] = pair(2, 512, 5);
  torch::manual_seed(12);
  HDMNet n(tiny());
  n->eval();
  torch::InferenceMode g;
  const HDMNetOutput once = n->forward(src, tgt), thrice = n->forward(src, tgt, nullptr, 3);
  // The reference, composed by hand from the modules: the coarse step, then layers 2 and 1 three times, each time
  // from the last layer-1 estimate with the coarse step's keypoints and confidences.
  auto [s, t] = n->features(src, tgt);
  const auto [coarse, fine2, fine1] = modules(n);
  ASSERT_TRUE(coarse && fine2 && fine1);
  const RegistrationStep c = coarse->forward(point_set(s[2]), point_set(t[2]));
  RegistrationStep start = c, l1;
  for (int pass = 0; pass < 3; ++pass) {
    const RegistrationStep l2 = fine2->forward(point_set(s[1]), point_set(t[1]), start);
    l1 = fine1->forward(point_set(s[0]), point_set(t[0]), l2);
    start = c;
    start.R = l1.R;
    start.t = l1.t;
  }
  EXPECT_TRUE(torch::allclose(thrice.R(), l1.R, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(thrice.t(), l1.t, 1e-5, 1e-5));
  EXPECT_TRUE(torch::equal(thrice.steps[2].R, once.steps[2].R));  // the coarse layer runs once
  EXPECT_FALSE(torch::allclose(thrice.R(), once.R()));
  EXPECT_THROW(n->forward(src, tgt, nullptr, 0), c10::Error);
}

TEST(HDMNet, TopOfViewIsTheQuantileOfTheFarReturnsElevations) {
  // Cloud 0: 200 returns 10 m away at elevations -10 + 0.07 i deg, and 50 returns 3 m away at 40 deg (too near to
  // count). Cloud 1: only near returns.
  const int64_t far = 200, near = 50;
  auto xyz = torch::zeros({2, far + near, 3}, torch::kDouble);
  std::vector<double> elevations;
  for (int64_t i = 0; i < far + near; ++i) {
    const double azimuth = 0.1 * static_cast<double>(i);
    const double e = i < far ? (-10 + 0.07 * static_cast<double>(i)) * M_PI / 180 : 40 * M_PI / 180;
    const double r = i < far ? 10.0 : 3.0;
    if (i < far) elevations.push_back(e);
    for (int64_t b = 0; b < 2; ++b) {
      const double rb = b == 0 ? r : 3.0;
      xyz[b][i][0] = rb * std::cos(azimuth);
      xyz[b][i][1] = rb * std::sin(azimuth);
      xyz[b][i][2] = rb * std::tan(e);
    }
  }
  // By hand: the 0.99 quantile of the 200 sorted far elevations, linearly interpolated between ranks 197 and 198.
  std::sort(elevations.begin(), elevations.end());
  const double pos = 0.99 * (far - 1), expected = elevations[197] + (pos - 197) * (elevations[198] - elevations[197]);
  const auto top = top_of_view(xyz);
  ASSERT_EQ(top.sizes(), torch::IntArrayRef({2}));
  EXPECT_NEAR(top[0].item<double>(), expected, 1e-9);
  EXPECT_TRUE(std::isnan(top[1].item<double>()));
  EXPECT_THROW(top_of_view(xyz, 1.5), c10::Error);
}

TEST(HDMNet, TheViewLimitLeavesOutOfTheKabschTheKeypointsTheTargetSeesAboveIt) {
  auto [src, tgt] = pair(2, 512, 7);
  torch::manual_seed(13);
  HDMNet n(tiny());
  n->eval();
  torch::InferenceMode g;
  auto [s, t] = n->features(src, tgt);
  const auto [coarse, fine2, fine1] = modules(n);
  ASSERT_TRUE(coarse && fine2);
  const RegistrationStep c = coarse->forward(point_set(s[2]), point_set(t[2]));
  const RegistrationStep plain = fine2->forward(point_set(s[1]), point_set(t[1]), c);
  // The source keypoints moved by the coarse estimate, and their elevations from the target's sensor, by hand.
  const auto src_kp = s[1].keypoints.to(torch::kDouble);
  const int64_t B = src_kp.size(0), N = src_kp.size(1);
  std::vector<std::vector<double>> elevation(B, std::vector<double>(N));
  for (int64_t b = 0; b < B; ++b) {
    const auto R = c.R[b].to(torch::kDouble), tr = c.t[b].to(torch::kDouble);
    for (int64_t i = 0; i < N; ++i) {
      const auto p = torch::matmul(R, src_kp[b][i]) + tr;
      elevation[b][i] = std::atan2(p[2].item<double>(), std::hypot(p[0].item<double>(), p[1].item<double>()));
    }
  }
  // A limit at the 80th percentile of each cloud's moved elevations: the keypoints above it weigh 0 where the rest
  // keep more than half the confidence, and otherwise nothing is left out.
  auto limit = torch::zeros({B});
  for (int64_t b = 0; b < B; ++b) {
    std::vector<double> e = elevation[b];
    std::nth_element(e.begin(), e.begin() + N * 8 / 10, e.end());
    limit[b] = e[static_cast<std::size_t>(N * 8 / 10)];
  }
  const RegistrationStep limited = fine2->forward(point_set(s[1]), point_set(t[1]), c, limit);
  EXPECT_TRUE(torch::equal(limited.confidence, plain.confidence));  // the matching is untouched
  int dropped = 0;
  for (int64_t b = 0; b < B; ++b) {
    double total = 0, kept = 0;
    for (int64_t i = 0; i < N; ++i) {
      const double w = plain.confidence[b][i].item<double>();
      total += w;
      if (elevation[b][i] <= limit[b].item<double>()) kept += w;
    }
    const bool used = kept > 0.5 * total;
    for (int64_t i = 0; i < N; ++i) {
      if (std::abs(elevation[b][i] - limit[b].item<double>()) < 1e-6) continue;  // float rounding at the limit
      const bool above = elevation[b][i] > limit[b].item<double>();
      const double expected = used && above ? 0.0 : plain.confidence[b][i].item<double>();
      EXPECT_NEAR(limited.weight[b][i].item<double>(), expected, 1e-7) << b << " " << i;
      dropped += used && above;
    }
  }
  EXPECT_GT(dropped, 0);
  EXPECT_FALSE(torch::allclose(limited.R, plain.R));
  // A limit below every keypoint would leave out all the confidence, and a NaN one knows no view: neither leaves
  // anything out, so the estimate is the plain one.
  for (const double none : {-M_PI / 2, static_cast<double>(NAN)}) {
    const RegistrationStep all = fine2->forward(point_set(s[1]), point_set(t[1]), c, torch::full({B}, none));
    EXPECT_TRUE(torch::equal(all.weight, plain.confidence)) << none;
    EXPECT_TRUE(torch::allclose(all.R, plain.R, 1e-6, 1e-7)) << none;
  }
  // Through the whole network: a limit of the wrong shape is refused.
  FineControls wrong;
  wrong.view_limit = torch::zeros({B + 1});
  EXPECT_THROW(n->register_pyramids(s, t, nullptr, wrong), c10::Error);
}
