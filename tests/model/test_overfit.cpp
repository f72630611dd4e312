// A small configuration must be able to fit one pair: the registration loss falls at least 10x.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/model/hdmnet.h"
#include "hdmnet/model/losses.h"
#include "model_test_util.h"

using namespace hdmnet;
using namespace hdmnet::model;

namespace {
// A street: ground, two facades with recesses, poles; seen from two poses 2 m and 8 degrees apart.
PointCloud street(uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  for (int i = 0; i < 6000; ++i) c.xyz.emplace_back(rng.uniform(-30, 30), rng.uniform(-10, 10), -1.7);
  for (int i = 0; i < 6000; ++i) {
    const double x = rng.uniform(-30, 30);
    const double recess = std::fmod(std::abs(x), 8.0) < 2.0 ? 1.0 : 0.0;
    c.xyz.emplace_back(x, (i % 2 ? 10.0 : -10.0) + (i % 2 ? recess : -recess), rng.uniform(-1.7, 6));
  }
  for (int i = 0; i < 1500; ++i) {
    const double a = rng.uniform(0, 6.283);
    const double x = -25 + 7 * (i % 8);
    c.xyz.emplace_back(x + 0.2 * std::cos(a), 7 + 0.2 * std::sin(a), rng.uniform(-1.7, 3));
  }
  return c;
}
}  // namespace

TEST(HDMNet, OverfitsOnePairTenfold) {
  HDMNetOptions o;
  o.num_points = 1024;
  o.layers[0] = {256, 16, {16, 16, 32}, {16, 32}};
  o.layers[1] = {128, 16, {32, 32, 64}, {32, 64}};
  o.layers[2] = {64, 8, {32, 32, 64}, {32, 64}};
  o.coarse_width = 64;
  o.mask_hidden = 16;
  torch::manual_seed(0);
  HDMNet net(o);
  net->train();

  const PointCloud scene = street(1);
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(8.0 * M_PI / 180.0, 0, 0);
  T.translation() = Eigen::Vector3d(2.0, 0.5, 0.0);
  geometry::PreprocessOptions p;
  p.num_points = 1024;
  p.seed = 1;
  const PointCloud src = preprocess(scene, p);
  p.seed = 2;
  const PointCloud tgt = preprocess(transformed(scene, T), p);
  const auto S = hdmnet::model::test::cloud_batch(src), Tt = hdmnet::model::test::cloud_batch(tgt);
  Eigen::Matrix<float, 3, 3, Eigen::RowMajor> R_rows = T.linear().cast<float>();
  const auto R_gt = torch::from_blob(R_rows.data(), {1, 3, 3}, torch::kFloat).clone();
  const auto t_gt = torch::tensor({2.0f, 0.5f, 0.0f}).view({1, 3});

  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(2e-3));
  double first = 0, best = 1e9;
  int steps = 0;
  for (int step = 0; step < 300; ++step, ++steps) {
    opt.zero_grad();
    const auto out = net->forward(S, Tt);
    auto loss = registration_loss(out, R_gt, t_gt, 1.8);
    loss.backward();
    opt.step();
    const double v = loss.item<double>();
    if (step == 0) first = v;
    best = std::min(best, v);
    if (best < first / 10.0) break;
  }
  std::printf("registration loss %.4f -> %.4f in %d steps\n", first, best, steps + 1);
  EXPECT_LT(best, first / 10.0) << "registration loss " << first << " -> best " << best;
}
