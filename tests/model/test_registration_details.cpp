// HDMNetRegistration::register_scans_detailed: the pictures' data are the network's own tensors, in the scans'
// coordinates, from the same code path as register_scans.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/kabsch.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/methods.h"
#include "hdmnet/model/runtime.h"
#include "model_test_util.h"
#include "test_util.h"

using namespace hdmnet;
using namespace hdmnet::model;

namespace {
HDMNetOptions tiny() { return hdmnet::model::test::tiny_options(); }

// A registration of the checkpoint at `path` (empty: random weights) on the CPU with sampling seed `seed`.
HDMNetRegistrationOptions on_cpu(const std::string& path, uint64_t seed) {
  HDMNetRegistrationOptions o;
  o.model_path = path;
  o.device = "cpu";
  o.seed = seed;
  return o;
}

// Walls and a floor far from the origin (x around 1000 m): a coordinate change inside (centring, scaling) that
// were not undone would move the keypoints away from the cloud.
PointCloud scene(uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  for (int i = 0; i < 3000; ++i) {
    const double u = rng.uniform(-20, 20), v = rng.uniform(0, 5);
    c.xyz.emplace_back(1000 + u, 200 + (i % 3 == 0 ? -6.0 : 6.0), v);
    c.xyz.emplace_back(1000 + u, 200 + rng.uniform(-6, 6), 0.0);
  }
  return c;
}

// A tiny network of random weights drawn under `seed`, saved at dir/tiny.pt with metadata {"trained": trained}: its
// path.
std::string tiny_checkpoint(hdmnet::test::TempDir& dir, uint64_t seed, bool trained) {
  torch::manual_seed(seed);
  HDMNet net(tiny());
  save_checkpoint(dir.file("tiny.pt"), net, {{"trained", trained}});
  return dir.file("tiny.pt");
}

}  // namespace

TEST(HDMNetRegistration, DetailsAreTheNetworksTensorsInTheScansCoordinates) {
  hdmnet::test::TempDir dir;
  const std::string model = tiny_checkpoint(dir, 21, false);

  const PointCloud source = scene(1);
  Transform T = Transform::Identity();
  T.translation() = Eigen::Vector3d(1.5, -0.5, 0.0);
  const PointCloud target = transformed(scene(2), T);

  HDMNetRegistration reg(on_cpu(model, 4));
  const RegistrationDetails d = reg.register_scans_detailed(source, target);
  const RegistrationResult r = hdmnet::register_scans(reg, source, target);
  EXPECT_TRUE(d.result.T_target_source.isApprox(r.T_target_source, 1e-9));
  EXPECT_EQ(d.result.confidence, r.confidence);
  EXPECT_GT(d.result.timings.network_ms, 0.0);
  EXPECT_DOUBLE_EQ(d.result.timings.end_to_end_ms, d.result.timings.preprocess_ms + d.result.timings.method_ms);
  EXPECT_DOUBLE_EQ(r.timings.end_to_end_ms, r.timings.preprocess_ms + r.timings.method_ms);

  // The inputs are register_scans' preprocessing: source seed, target seed + 1.
  geometry::PreprocessOptions p = reg.preprocessing();
  const PointCloud src_in = preprocess(source, p);
  p.seed += 1;
  const PointCloud tgt_in = preprocess(target, p);
  ASSERT_EQ(d.source.size(), 512u);
  ASSERT_EQ(d.target.size(), 512u);
  EXPECT_EQ(d.source.xyz, src_in.xyz);
  EXPECT_EQ(d.target.xyz, tgt_in.xyz);

  // The same checkpoint run by hand on those inputs gives the same keypoints and coarse matches.
  HDMNet back = load_checkpoint(model, torch::kCPU);
  back->eval();
  torch::InferenceMode guard;
  using hdmnet::model::test::cloud_batch;
  const HDMNetOutput out = back->forward(cloud_batch(src_in), cloud_batch(tgt_in));
  const int sizes[3] = {128, 64, 32};
  for (int l = 0; l < 3; ++l) {
    ASSERT_EQ(d.source_keypoints[l].size(), static_cast<std::size_t>(sizes[l])) << "layer " << l + 1;
    ASSERT_EQ(d.target_keypoints[l].size(), static_cast<std::size_t>(sizes[l])) << "layer " << l + 1;
    const auto ks = out.source[l].keypoints[0], kt = out.target[l].keypoints[0];
    for (int i = 0; i < sizes[l]; ++i)
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(d.source_keypoints[l][i][a], ks[i][a].item<float>(), 1e-3) << "layer " << l + 1 << " point " << i;
        EXPECT_NEAR(d.target_keypoints[l][i][a], kt[i][a].item<float>(), 1e-3) << "layer " << l + 1 << " point " << i;
      }
  }
  ASSERT_EQ(d.coarse_matches.size(), 32u);
  const auto xs = out.steps[2].source[0], ys = out.steps[2].correspondence[0], cs = out.steps[2].confidence[0];
  for (int i = 0; i < 32; ++i) {
    const KeypointMatch& m = d.coarse_matches[i];
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(m.source[a], xs[i][a].item<float>(), 1e-3);
      EXPECT_NEAR(m.target[a], ys[i][a].item<float>(), 1e-3);
    }
    EXPECT_NEAR(m.confidence, cs[i].item<float>(), 1e-6);
    EXPECT_GE(m.confidence, 0.0);
    EXPECT_LE(m.confidence, 1.0);
    // The layer-3 source keypoints are the pyramid's.
    EXPECT_TRUE(m.source.cast<float>().isApprox(d.source_keypoints[2][i], 1e-6f));
  }

  // In the scans' coordinates: every keypoint and correspondence lies within its cloud's bounds (keypoints are
  // weighted means of neighbours, correspondences weighted means of target keypoints).
  auto inside = [](const Eigen::Vector3f& q, const PointCloud& c) {
    const geometry::Bounds b = compute_bounds(c);
    return (q.array() >= b.min.array() - 1e-3f).all() && (q.array() <= b.max.array() + 1e-3f).all();
  };
  for (int l = 0; l < 3; ++l) {
    for (const auto& q : d.source_keypoints[l]) EXPECT_TRUE(inside(q, d.source)) << q.transpose();
    for (const auto& q : d.target_keypoints[l]) EXPECT_TRUE(inside(q, d.target)) << q.transpose();
  }
  for (const auto& m : d.coarse_matches) EXPECT_TRUE(inside(m.target.cast<float>(), d.target)) << m.target.transpose();
}

TEST(HDMNetRegistration, EachFineLayersEstimateIsTheWeightedKabschOfItsMatches) {
  hdmnet::test::TempDir dir;
  const std::string model = tiny_checkpoint(dir, 23, false);
  Transform T = Transform::Identity();
  T.translation() = Eigen::Vector3d(1.5, -0.5, 0.0);
  // With the view limit too (the walls are 1 km away, 0 to 0.29 deg up: 0.1 deg below the top of that view, a share
  // of the wall keypoints is left out of the Kabsch steps, with weight 0 in the matches).
  for (const double margin : {0.0, 0.1}) {
    HDMNetRegistrationOptions o = on_cpu(model, 4);
    o.view_margin_deg = margin;
    HDMNetRegistration reg(o);
    const RegistrationDetails d = reg.register_scans_detailed(scene(1), transformed(scene(2), T));
    const std::size_t sizes[2] = {128, 64};
    std::size_t weightless = 0;
    for (std::size_t l = 0; l < 2; ++l) {
      const std::vector<KeypointMatch>& m = d.fine_matches[l];
      ASSERT_EQ(m.size(), sizes[l]) << "layer " << l + 1;
      std::vector<Eigen::Vector3d> xs, ys;
      std::vector<double> w;
      for (const KeypointMatch& k : m) {
        xs.push_back(k.source);
        ys.push_back(k.target);
        w.push_back(k.confidence);
      }
      // The double-precision Kabsch of this library's geometry (not the network's float one) on the layer's matches,
      // with the source keypoints where the pyramid put them, gives the layer's cumulative estimate.
      const geometry::KabschResult k = geometry::weighted_kabsch(xs, ys, w);
      ASSERT_TRUE(k.valid) << k.reason;
      const Transform& layer = d.layer_T_target_source[l];
      EXPECT_LT(geometry::rre_deg(k.T_target_source, layer), 0.01) << "layer " << l + 1;
      EXPECT_LT(geometry::rte_m(k.T_target_source, layer), 0.05) << "layer " << l + 1;
      for (std::size_t i = 0; i < m.size(); ++i) {
        EXPECT_TRUE(m[i].source.cast<float>().isApprox(d.source_keypoints[l][i], 1e-6f)) << "layer " << l + 1;
        weightless += m[i].confidence == 0;
      }
    }
    if (margin > 0)
      EXPECT_GT(weightless, 0u);
    else
      EXPECT_EQ(weightless, 0u);
  }
  // The method registry's view_margin_deg; a negative margin is refused.
  MethodConfig c;
  c.settings = {{"model", model}, {"view_margin_deg", "1.5"}};
  EXPECT_EQ(registration_options(c).view_margin_deg, 1.5);
  HDMNetRegistrationOptions bad = on_cpu(model, 4);
  bad.view_margin_deg = -1;
  EXPECT_THROW(HDMNetRegistration{bad}, hdmnet::Error);
}

TEST(HDMNetRegistration, TheFineLayersStartWhereTheyAreTold) {
  hdmnet::test::TempDir dir;
  const std::string model = tiny_checkpoint(dir, 24, false);
  const PointCloud source = scene(1), target = scene(2);
  HDMNetRegistration reg(on_cpu(model, 4));
  const RegistrationDetails plain = reg.register_scans_detailed(source, target);
  // A start 4 m along the walls from the truth (the identity; the two scans sample the same walls): the fine layers
  // search their candidates around the source keypoints moved there, so their estimate keeps the source near where
  // the start puts it (random weights rotate about the origin, 1 km away: compare where the source's centre goes).
  Transform start = Transform::Identity();
  start.translation() = Eigen::Vector3d(4.0, 0.0, 0.0);
  const RegistrationDetails moved = reg.register_scans_detailed(source, target, start);
  EXPECT_TRUE(moved.layer_T_target_source[2].isApprox(plain.layer_T_target_source[2], 1e-9));  // the coarse layer
  EXPECT_TRUE(moved.result.T_target_source.isApprox(moved.layer_T_target_source[0], 1e-9));
  const Eigen::Vector3d centre(1000, 200, 1.25);
  const Transform& result = moved.result.T_target_source;
  EXPECT_LT((result * centre - start * centre).norm(), 1.5);
  EXPECT_GT((result * centre - plain.result.T_target_source * centre).norm(), 2.5);
  // The same through the network by hand: layer 2 started at the start's R, t.
  HDMNet back = load_checkpoint(model, torch::kCPU);
  back->eval();
  torch::InferenceMode guard;
  geometry::PreprocessOptions p = reg.preprocessing();
  const PointCloud src_in = preprocess(source, p);
  p.seed += 1;
  const PointCloud tgt_in = preprocess(target, p);
  using hdmnet::model::test::cloud_batch;
  auto [s, t] = back->features(cloud_batch(src_in), cloud_batch(tgt_in));
  const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> R = start.linear().cast<float>();
  const Eigen::Vector3f tr = start.translation().cast<float>();
  const FineStart fs{torch::from_blob(const_cast<float*>(R.data()), {1, 3, 3}, torch::kFloat).clone(),
                     torch::from_blob(const_cast<float*>(tr.data()), {1, 3}, torch::kFloat).clone()};
  FineControls fine;
  fine.start = &fs;
  const HDMNetOutput out = back->register_pyramids(s, t, nullptr, fine);
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(moved.result.T_target_source.translation()[a], out.t()[0][a].item<float>(), 1e-3);
  // A start of the wrong shape is refused with the shapes named.
  const FineStart wrong{torch::eye(3).unsqueeze(0), torch::zeros({2, 3})};
  fine.start = &wrong;
  EXPECT_THROW(back->register_pyramids(s, t, nullptr, fine), c10::Error);
}

TEST(HDMNetRegistration, RandomWeightsLeaveTheCallersRandomStreamAlone) {
  torch::manual_seed(77);
  const auto expected = torch::rand({8});
  torch::manual_seed(77);
  HDMNetRegistration random_weights(on_cpu("", 3));  // initialised under its own seed
  EXPECT_FALSE(random_weights.trained());
  EXPECT_NE(random_weights.describe().find("RANDOM WEIGHTS"), std::string::npos);
  EXPECT_TRUE(torch::equal(torch::rand({8}), expected));
  // Two models from the same seed have the same weights: the seed, not the caller's stream, decides them.
  const PointCloud source = scene(1), target = scene(2);
  HDMNetRegistration again(on_cpu("", 3));
  EXPECT_TRUE(hdmnet::register_scans(random_weights, source, target)
                  .T_target_source.isApprox(hdmnet::register_scans(again, source, target).T_target_source, 1e-12));
}

TEST(Runtime, RegistrationLeavesLibTorchsThreadCountAlone) {
  // LibTorch's count is process-wide: a registration runs on it and never changes it.
  const int before = hdmnet::model::runtime_threads();
  HDMNetRegistration random_weights(on_cpu("", 3));
  (void)hdmnet::register_scans(random_weights, scene(1), scene(2));
  EXPECT_EQ(hdmnet::model::runtime_threads(), before);
}

TEST(Runtime, NestedTorchSeedsRestoreInTurn) {
  torch::manual_seed(5);
  const auto expected = torch::rand({4});
  torch::manual_seed(5);
  {
    const hdmnet::model::ScopedTorchSeed outer(1);
    const auto a = torch::rand({4});
    {
      const hdmnet::model::ScopedTorchSeed inner(1);  // the same thread may nest guards
      EXPECT_TRUE(torch::equal(torch::rand({4}), a));
    }
  }
  EXPECT_TRUE(torch::equal(torch::rand({4}), expected));
}

TEST(HDMNetRegistration, FindShippedModelTakesTheFirstFolderThatHasIt) {
  hdmnet::test::TempDir dir;
  namespace fs = std::filesystem;
  fs::create_directories(dir.file("a"));
  fs::create_directories(dir.file("b"));
  fs::create_directories(dir.file("c"));
  hdmnet::test::write_bytes(dir.file("b/hdmnet_kitti.pt"), "x");
  hdmnet::test::write_bytes(dir.file("c/hdmnet_kitti.pt"), "y");
  EXPECT_EQ(find_shipped_model({dir.file("a"), dir.file("b"), dir.file("c")}),
            fs::weakly_canonical(dir.file("b/hdmnet_kitti.pt")).string());
  EXPECT_EQ(find_shipped_model({dir.file("a")}), "");
}

TEST(HDMNetRegistration, ModelIdIsItsStepAndTheHashOfItsBytes) {
  hdmnet::test::TempDir dir;
  HDMNet net(tiny());
  save_checkpoint(dir.file("m.pt"), net, {{"trained", true}, {"step", 1234}});
  save_checkpoint(dir.file("u.pt"), net, {{"trained", false}});
  // FNV-1a 64 over the file's bytes, computed here byte by byte.
  const auto fnv = [](const std::string& bytes) {
    uint64_t h = 14695981039346656037ull;
    for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    char text[40];
    std::snprintf(text, sizeof text, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
    return std::string(text);
  };
  EXPECT_EQ(model_id(dir.file("m.pt")), "step 1234, " + fnv(hdmnet::test::read_bytes(dir.file("m.pt"))));
  EXPECT_EQ(model_id(dir.file("u.pt")), "untrained, " + fnv(hdmnet::test::read_bytes(dir.file("u.pt"))));
  EXPECT_EQ(model_id(""), "random weights");
  EXPECT_THROW(model_id(dir.file("missing.pt")), hdmnet::FileError);
}

TEST(HDMNetRegistration, ItsVariantNamesTheCheckpointsArchitecture) {
  hdmnet::test::TempDir dir;
  const auto variant_of = [&](const HDMNetOptions& o) {
    HDMNet net(o);
    save_checkpoint(dir.file("v.pt"), net, {{"trained", true}});
    return HDMNetRegistration(on_cpu(dir.file("v.pt"), 4)).variant();
  };
  EXPECT_EQ(variant_of(tiny()), "");  // HDMNet itself
  HDMNetOptions o = tiny();
  o.double_matching = false;
  o.mask = false;
  EXPECT_EQ(variant_of(o), "w/o DM, w/o mask");
  o = tiny();
  o.sparse_to_denser = false;
  o.feature_similarity = false;
  EXPECT_EQ(variant_of(o), "w/o STD, w/o f_s");
  o = tiny();
  o.hregnet_mode = true;
  o.double_matching = false;  // HRegNet's coarse layer has no DM, STD or f_s to name
  EXPECT_EQ(variant_of(o), "HRegNet coarse layer");
}

TEST(HDMNetRegistration, BelowTheCalibratedConfidenceTheEstimateIsDeclined) {
  hdmnet::test::TempDir dir;
  const std::string model = tiny_checkpoint(dir, 22, true);
  const PointCloud source = scene(1), target = scene(2);
  HDMNetRegistration plain(on_cpu(model, 4));
  const RegistrationResult r = hdmnet::register_scans(plain, source, target);
  ASSERT_TRUE(r.valid) << r.message;  // no threshold stored: nothing declined
  EXPECT_EQ(plain.min_confidence(), 0.0);
  // A threshold above the result's confidence, stored with the model: the same estimate, declined, with the reason.
  const double t = r.confidence * 2 + 1e-6;
  write_checkpoint_with_metadata(model, dir.file("calibrated.pt"), kValidityMetadataKey,
                                 "{\"min_confidence\": " + std::to_string(t) + ", \"description\": \"by hand\"}");
  HDMNetRegistration calibrated(on_cpu(dir.file("calibrated.pt"), 4));
  EXPECT_DOUBLE_EQ(calibrated.min_confidence(), std::stod(std::to_string(t)));
  const RegistrationResult d = hdmnet::register_scans(calibrated, source, target);
  EXPECT_FALSE(d.valid);
  EXPECT_TRUE(d.declined);
  EXPECT_TRUE(d.T_target_source.isApprox(r.T_target_source, 1e-12));
  EXPECT_NE(d.message.find("below the threshold"), std::string::npos) << d.message;
  EXPECT_NE(d.message.find("by hand"), std::string::npos) << d.message;
  // The caller's threshold wins: 0 never declines.
  HDMNetRegistrationOptions never_declines = on_cpu(dir.file("calibrated.pt"), 4);
  never_declines.min_confidence = 0.0;
  HDMNetRegistration off(never_declines);
  EXPECT_TRUE(hdmnet::register_scans(off, source, target).valid);
  EXPECT_THROW(write_checkpoint_with_metadata(model, dir.file("x.pt"), "validity", "{oops"), Error);
}

namespace {
// A scan of a cylinder 20 m around the sensor, one ring per elevation, a return every 0.2 deg of azimuth: the beam
// structure of a spinning LiDAR, with the spacing known exactly.
PointCloud rings(int beams, double top_deg, double spacing_deg) {
  PointCloud c;
  for (int b = 0; b < beams; ++b) {
    const double el = (top_deg - b * spacing_deg) * M_PI / 180.0;
    for (int k = 0; k < 1800; ++k) {
      const double az = k * 0.2 * M_PI / 180.0;
      c.xyz.emplace_back(20.0 * std::cos(az), 20.0 * std::sin(az), 20.0 * std::tan(el));
    }
  }
  return c;
}
}  // namespace

TEST(HDMNetRegistration, ScansOfAnotherSensorThanTheModelsAreSaidToBe) {
  hdmnet::test::TempDir dir;
  HDMNet net(tiny());
  const PointCloud beams64 = rings(64, 2.0, 0.42), beams32 = rings(32, 10.67, 1.33), beams16 = rings(16, 15, 2.0);
  // No sensor record: a checkpoint trained before the trainer wrote one saw HDL-64E scans (0.5 deg).
  save_checkpoint(dir.file("old.pt"), net, {{"trained", true}});
  const HDMNetRegistration old(on_cpu(dir.file("old.pt"), 0));
  EXPECT_EQ(old.sensor_name(), "hdl64e");
  EXPECT_EQ(old.check_scan(beams64), "");
  EXPECT_NE(old.check_scan(beams32).find("1.33 deg apart"), std::string::npos) << old.check_scan(beams32);
  EXPECT_NE(old.check_scan(beams16).find("(hdl64e) 0.50 deg"), std::string::npos) << old.check_scan(beams16);
  // Trained since the trainer records its sensor, on real scans of a sensor not named: nothing to compare with.
  save_checkpoint(dir.file("real.pt"), net, {{"trained", true}, {"sensor_mounting", "kitti"}});
  const HDMNetRegistration real(on_cpu(dir.file("real.pt"), 0));
  EXPECT_EQ(real.sensor_name(), "");
  EXPECT_EQ(real.check_scan(beams16), "");
  // A 32-beam model: the other way round.
  nlohmann::json elevations = nlohmann::json::array();
  for (int b = 0; b < 32; ++b) elevations.push_back(10.67 - b * 1.3336);
  save_checkpoint(dir.file("hdl32.pt"), net,
                  {{"trained", true}, {"sensor", {{"name", "hdl32e"}, {"beams", 32}, {"elevations_deg", elevations}}}});
  HDMNetRegistration hdl32(on_cpu(dir.file("hdl32.pt"), 0));
  EXPECT_EQ(hdl32.sensor_name(), "hdl32e");
  EXPECT_EQ(hdl32.check_scan(beams32), "");
  EXPECT_NE(hdl32.check_scan(beams64).find("0.42 deg apart"), std::string::npos);
  // register_scans passes it on, whatever the result; random weights and beamless clouds say nothing.
  EXPECT_NE(register_scans(hdl32, beams64, beams64).warning, "");
  EXPECT_EQ(register_scans(hdl32, beams32, beams32).warning, "");
  EXPECT_EQ(HDMNetRegistration(on_cpu("", 0)).check_scan(beams32), "");
  EXPECT_EQ(old.check_scan(scene(1)), "");  // 20 m walls seen from far away: too few returns within 80 m
}

TEST(HDMNetRegistration, TheModelsSensorMountingIsTheDefaultAndItsShippedFileIsNamedByTheSensor) {
  hdmnet::test::TempDir dir;
  HDMNet net(tiny());
  save_checkpoint(dir.file("nus.pt"), net, {{"trained", true}, {"sensor_mounting", "nuscenes"}});
  save_checkpoint(dir.file("kitti.pt"), net, {{"trained", true}});
  EXPECT_EQ(model_sensor_mounting(dir.file("nus.pt")), "nuscenes");
  EXPECT_EQ(model_sensor_mounting(dir.file("kitti.pt")), "kitti");
  EXPECT_EQ(model_sensor_mounting(""), "kitti");
  EXPECT_THROW(model_sensor_mounting(dir.file("missing.pt")), hdmnet::FileError);
  // The method registry's default mounting: the model's; a given one wins.
  MethodConfig c;
  c.settings = {{"model", dir.file("nus.pt")}};
  EXPECT_FALSE(registration_options(c).T_kitti_sensor.has_value());  // resolved with the weights
  EXPECT_TRUE(HDMNetRegistration(registration_options(c)).T_network_scan().isApprox(sensor_mounting("nuscenes")));
  c.settings["sensor_mounting"] = "kitti";
  EXPECT_TRUE(registration_options(c).T_kitti_sensor->isApprox(Transform::Identity()));
  EXPECT_TRUE(HDMNetRegistration(registration_options(c)).T_network_scan().isApprox(Transform::Identity()));
  EXPECT_EQ(shipped_model_name("kitti"), "hdmnet_kitti.pt");
  EXPECT_EQ(shipped_model_name("hdl64e"), "hdmnet_kitti.pt");
  EXPECT_EQ(shipped_model_name("nuscenes"), "hdmnet_hdl32e.pt");
  EXPECT_EQ(shipped_model_name("vlp16"), "hdmnet_vlp16.pt");
}

TEST(HDMNetRegistration, KeypointsGivenAtTestTimeReplaceTheModelsPerLayer) {
  hdmnet::test::TempDir dir;
  const std::string model = tiny_checkpoint(dir, 25, true);  // 128 / 64 / 32 keypoints
  HDMNetRegistrationOptions o = on_cpu(model, 4);
  o.keypoints = {256, 0, 16};  // 0 keeps the model's
  HDMNetRegistration reg(o);
  const RegistrationDetails d = reg.register_scans_detailed(scene(1), scene(2));
  EXPECT_EQ(d.source_keypoints[0].size(), 256u);
  EXPECT_EQ(d.source_keypoints[1].size(), 64u);
  EXPECT_EQ(d.source_keypoints[2].size(), 16u);
  EXPECT_EQ(d.fine_matches[0].size(), 256u);
  EXPECT_EQ(d.coarse_matches.size(), 16u);
  o.keypoints = {100000, 0, 0};  // more than the layer's 512 input points
  EXPECT_THROW(HDMNetRegistration{o}, hdmnet::Error);
  // The method registry's N1/N2/N3.
  MethodConfig c;
  c.settings = {{"model", model}, {"keypoints", "256/0/16"}};
  EXPECT_EQ(registration_options(c).keypoints, (std::array<int, 3>{256, 0, 16}));
  for (const char* bad : {"256/64", "256/64/32/16", "256//32", "a/64/32", "-1/64/32"}) {
    c.settings["keypoints"] = bad;
    EXPECT_THROW(registration_options(c), hdmnet::Error) << bad;
  }
}

TEST(HDMNetRegistration, TheModelsFinePassesAreTheDefaultAndAGivenNumberWins) {
  hdmnet::test::TempDir dir;
  torch::manual_seed(23);
  HDMNet net(tiny());
  save_checkpoint(dir.file("plain.pt"), net, {{"trained", true}});
  write_checkpoint_with_metadata(dir.file("plain.pt"), dir.file("three.pt"), kFinePassesMetadataKey, "3");
  write_checkpoint_with_metadata(dir.file("plain.pt"), dir.file("bad.pt"), kFinePassesMetadataKey, "-1");
  const PointCloud source = scene(1), target = scene(2);
  auto registered = [&](const std::string& model, int passes) {
    HDMNetRegistrationOptions o = on_cpu(dir.file(model), 4);
    o.fine_passes = passes;
    HDMNetRegistration reg(o);
    return std::make_pair(reg.fine_passes(), hdmnet::register_scans(reg, source, target).T_target_source);
  };
  const auto [plain_passes, plain_T] = registered("plain.pt", 0);
  const auto [own_passes, own_T] = registered("three.pt", 0);
  const auto [given_passes, given_T] = registered("plain.pt", 3);
  EXPECT_EQ(plain_passes, 1);
  EXPECT_EQ(own_passes, 3);
  EXPECT_EQ(given_passes, 3);
  EXPECT_TRUE(own_T.isApprox(given_T, 1e-12));
  EXPECT_FALSE(own_T.isApprox(plain_T, 1e-6));
  EXPECT_EQ(registered("three.pt", 1).first, 1);
  EXPECT_THROW(registered("bad.pt", 0), hdmnet::FileError);
  EXPECT_THROW(registered("plain.pt", -2), hdmnet::Error);
  // The method registry: the model's, unless the option is given.
  MethodConfig c;
  c.settings = {{"model", dir.file("three.pt")}};
  EXPECT_EQ(HDMNetRegistration(registration_options(c)).fine_passes(), 3);
  c.settings["fine_passes"] = "2";
  EXPECT_EQ(HDMNetRegistration(registration_options(c)).fine_passes(), 2);
}
