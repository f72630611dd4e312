// Classical baselines: each recovers a known transform of a structured scene; ICP from the ground truth stays put
// on the real KITTI pairs; feature matching against brute force; bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "classical/synthetic_scene.h"
#include "hdmnet/classical/features.h"
#include "hdmnet/classical/icp.h"
#include "hdmnet/classical/methods.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

namespace hdmnet {
namespace {

using test::make_transform;
using test::synthetic_pair;

struct MethodCase {
  std::string name;
  Transform T;       // the offset to recover
  double max_rte_m;  // what counts as recovered
  double max_rre_deg;
};

// Readable test names in gtest and ctest.
void PrintTo(const MethodCase& c, std::ostream* os) { *os << c.name; }

std::unique_ptr<RegistrationMethod> make(const std::string& name) {
  ClassicalCommonOptions common;
  common.num_threads = 2;
  if (name == "icp_p2p") return make_icp_p2p_method(common);
  if (name == "icp_p2pl") return make_icp_p2pl_method(common);
  if (name == "fgr") return make_fgr_method(common);
  if (name == "ransac") return make_ransac_method(common);
  return make_identity_method(common);
}

class MethodRecovers : public ::testing::TestWithParam<MethodCase> {};

TEST_P(MethodRecovers, KnownTransformOfStructuredScene) {
  const MethodCase& c = GetParam();
  const auto pair = synthetic_pair(c.T);
  auto method = make(c.name);
  EXPECT_EQ(method->name(), c.name);
  const RegistrationResult r = method->register_pair(pair.source, pair.target);
  ASSERT_TRUE(r.valid) << r.message;
  const geometry::PairError e = geometry::evaluate_pair(r.T_target_source, pair.T_target_source);
  EXPECT_LT(e.rte_m, c.max_rte_m) << c.name;
  EXPECT_LT(e.rre_deg, c.max_rre_deg) << c.name;
  EXPECT_GE(r.timings.method_ms, 0.0);
  if (c.name != "identity") {
    EXPECT_GT(r.confidence, 0.3) << "fitness / inlier ratio of a correct alignment";
    EXPECT_LE(r.confidence, 1.0);
    EXPECT_GT(r.inliers, 100u);
  }
}

// ICP from the identity only converges for small offsets (that is the paper's point); the global methods are given a
// large one. Tolerances: the scene is sampled twice with 2 cm noise and voxelised at 0.3 m; FGR and RANSAC are not
// refined, so they are good to about their 0.45 m inlier distance.
INSTANTIATE_TEST_SUITE_P(
    Classical, MethodRecovers,
    ::testing::Values(MethodCase{"identity", Transform::Identity(), 1e-12, 1e-9},
                      MethodCase{"icp_p2p", make_transform(3, 0.5, -0.3, 0.6, -0.4, 0.05), 0.05, 0.2},
                      MethodCase{"icp_p2pl", make_transform(3, 0.5, -0.3, 0.6, -0.4, 0.05), 0.05, 0.2},
                      MethodCase{"fgr", make_transform(40, 2, -1, 6.0, -3.0, 0.3), 0.5, 1.5},
                      MethodCase{"ransac", make_transform(40, 2, -1, 6.0, -3.0, 0.3), 0.5, 1.5}),
    [](const auto& info) { return info.param.name; });

TEST(Icp, FromIdentityFailsOnLargeOffset) {
  // The expected failure mode of the paper's ICP rows: a 40 deg / 7 m offset is out of ICP's reach.
  const auto pair = synthetic_pair(make_transform(40, 0, 0, 6.0, -3.0, 0.0));
  for (const char* name : {"icp_p2p", "icp_p2pl"}) {
    const RegistrationResult r = make(name)->register_pair(pair.source, pair.target);
    const geometry::PairError e = geometry::evaluate_pair(r.T_target_source, pair.T_target_source);
    EXPECT_FALSE(e.success && e.rte_m < 0.3) << name << " should not recover a 40 deg offset from the identity";
  }
}

TEST(Icp, MultiscaleRecordsStagesAndConverges) {
  const auto pair = synthetic_pair(make_transform(2, 0, 0, 0.5, 0.3, 0.0));
  IcpOptions o;
  o.num_threads = 2;
  const RegistrationResult r =
      icp_point_to_plane_multiscale(pair.source, pair.target, Transform::Identity(), {1.0, 0.5, 0.3}, o);
  ASSERT_TRUE(r.valid) << r.message;
  EXPECT_EQ(r.stage_times_ms.size(), 3u);
  EXPECT_TRUE(r.stage_times_ms.count("icp_1.00m") && r.stage_times_ms.count("icp_0.30m"));
  EXPECT_LT(geometry::rte_m(r.T_target_source, pair.T_target_source), 0.05);
  EXPECT_LT(geometry::rre_deg(r.T_target_source, pair.T_target_source), 0.2);
}

TEST(Icp, GeneralizedRecoversASmallOffset) {
  // A refinement's job: from 2 deg / 0.6 m off to the known transform.
  const auto pair = synthetic_pair(make_transform(2, 0, 0, 0.5, 0.3, 0.0));
  IcpOptions o;
  o.num_threads = 2;
  const RegistrationResult r = icp_generalized(pair.source, pair.target, Transform::Identity(), o);
  ASSERT_TRUE(r.valid) << r.message;
  EXPECT_LT(geometry::rte_m(r.T_target_source, pair.T_target_source), 0.05);
  EXPECT_LT(geometry::rre_deg(r.T_target_source, pair.T_target_source), 0.2);
  EXPECT_GT(r.confidence, 0.5);
}

TEST(Icp, NoCorrespondenceIsInvalidNotSilent) {
  const auto pair = synthetic_pair(Transform::Identity());
  Transform far = Transform::Identity();
  far.translation() = Eigen::Vector3d(500, 0, 0);
  IcpOptions o;
  o.max_correspondence_distance_m = 0.5;
  const RegistrationResult r = icp_point_to_point(pair.source, pair.target, far, o);
  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.message.find("no correspondence"), std::string::npos) << r.message;
  EXPECT_EQ(r.inliers, 0u);
}

TEST(Icp, BadInputThrows) {
  const auto pair = synthetic_pair(Transform::Identity());
  const PointCloud empty;
  EXPECT_THROW(icp_point_to_plane(empty, pair.target, Transform::Identity()), Error);
  EXPECT_THROW(icp_point_to_point(pair.source, empty, Transform::Identity()), Error);
  IcpOptions bad;
  bad.max_correspondence_distance_m = 0;
  EXPECT_THROW(icp_point_to_plane(pair.source, pair.target, Transform::Identity(), bad), Error);
  bad = IcpOptions{};
  bad.max_iterations = 0;
  EXPECT_THROW(icp_point_to_point(pair.source, pair.target, Transform::Identity(), bad), Error);
  EXPECT_THROW(icp_point_to_plane_multiscale(pair.source, pair.target, Transform::Identity(), {}), Error);
  for (const char* name : {"identity", "icp_p2p", "icp_p2pl", "fgr", "ransac"})
    EXPECT_THROW(make(name)->register_pair(empty, pair.target), Error) << name;
}

TEST(Methods, BadOptionsThrowAtConstruction) {
  RansacMethodOptions r;
  r.confidence = 1.5;
  EXPECT_THROW(make_ransac_method({}, r), Error);
  r = RansacMethodOptions{};
  r.ransac_n = 2;
  EXPECT_THROW(make_ransac_method({}, r), Error);
  FgrMethodOptions f;
  f.division_factor = 1.0;
  EXPECT_THROW(make_fgr_method({}, f), Error);
  ClassicalCommonOptions c;
  c.num_threads = -1;
  EXPECT_THROW(make_icp_p2p_method(c), Error);
}

// Brute-force nearest neighbours in descriptor space, the reference for match_features.
std::vector<int> brute_nearest(const Eigen::MatrixXd& q, const Eigen::MatrixXd& d) {
  std::vector<int> out;
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    Eigen::Index best = 0;
    (d.colwise() - q.col(i)).colwise().squaredNorm().minCoeff(&best);
    out.push_back(static_cast<int>(best));
  }
  return out;
}

TEST(Features, MatchingEqualsBruteForce) {
  Rng rng(3);
  Eigen::MatrixXd s(33, 400), t(33, 500);
  for (Eigen::Index i = 0; i < s.size(); ++i) s.data()[i] = rng.uniform01();
  for (Eigen::Index i = 0; i < t.size(); ++i) t.data()[i] = rng.uniform01();
  // Plant 50 near-copies so that there are true mutual matches.
  for (int k = 0; k < 50; ++k) t.col(7 * k) = s.col(3 * k) + Eigen::VectorXd::Constant(33, 1e-4);
  const auto s2t = brute_nearest(s, t), t2s = brute_nearest(t, s);

  FeatureMatchOptions all;
  all.mutual = false;
  const auto m_all = match_features(s, t, all);
  ASSERT_EQ(m_all.size(), 400u);
  for (const auto& m : m_all) EXPECT_EQ(static_cast<int>(m.target), s2t[m.source]);

  const auto m_mut = match_features(s, t);
  std::vector<FeatureMatch> expected;
  for (int i = 0; i < 400; ++i)
    if (t2s[s2t[i]] == i) expected.push_back({static_cast<uint32_t>(i), static_cast<uint32_t>(s2t[i])});
  EXPECT_EQ(m_mut, expected);
  EXPECT_GE(m_mut.size(), 50u);
}

TEST(Features, MutualFallsBackWhenTooFew) {
  Eigen::MatrixXd s(2, 3), t(2, 3);
  s << 0, 1, 2, 0, 0, 0;
  t << 0.1, 1.1, 2.1, 0, 0, 0;
  FeatureMatchOptions o;
  o.min_mutual_matches = 4;  // more than can exist: every source point's nearest target is returned
  EXPECT_EQ(match_features(s, t, o).size(), 3u);
  EXPECT_THROW(match_features(s, Eigen::MatrixXd(3, 3), o), Error);
  EXPECT_THROW(match_features(Eigen::MatrixXd(2, 0), t, o), Error);
}

TEST(Features, FpfhShapeAndInvariance) {
  const auto pair = synthetic_pair(make_transform(30, 0, 0, 3, 1, 0));
  const Eigen::MatrixXd f = compute_fpfh(pair.target);
  EXPECT_EQ(f.rows(), 33);
  EXPECT_EQ(f.cols(), static_cast<Eigen::Index>(pair.target.size()));
  // A rotation about the sensor (the origin) keeps every normal's orientation towards it, so FPFH must not change
  // beyond the odd histogram bin flipped by float rounding.
  const PointCloud moved = transformed(pair.target, make_transform(25, 0, 0, 0, 0, 0));
  const Eigen::MatrixXd g = compute_fpfh(moved);
  EXPECT_LT((f - g).cwiseAbs().mean(), 0.01 * f.cwiseAbs().mean());
  EXPECT_THROW(compute_fpfh(PointCloud{}), Error);
}

// Point-to-plane ICP started at the refined ground truth of the real KITTI 00 pairs must stay there. That ground
// truth was made by an independent point-to-plane ICP (README of kitti00: ground z < -1.3 m and range < 3 m removed,
// 0.2 m voxels, 1.0 -> 0.5 -> 0.3 m), so with the same recipe ours must reproduce it closely...
struct RealPair {
  std::string name;
  PointCloud source, target;
  Transform T_gt;
};
std::vector<RealPair> real_pairs(const std::string& shared) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(shared) / "data" / "kitti00";
  const fs::path velo = root / "sequences" / "00" / "velodyne";
  std::vector<RealPair> out;
  for (const auto& p : io::read_pair_list((root / "pairs_refined" / "00.txt").string()))
    out.push_back({p.source + "-" + p.target, io::read_point_cloud((velo / (p.source + ".bin")).string()),
                   io::read_point_cloud((velo / (p.target + ".bin")).string()), p.T_target_source});
  return out;
}

PointCloud without_ground_and_ego(const PointCloud& c) {
  PointCloud out;
  for (const auto& p : c.xyz)
    if (p.z() >= -1.3f && p.norm() >= 3.0f) out.xyz.push_back(p);
  return out;
}

TEST(RealKitti, PointToPlaneReproducesRefinedGroundTruth) {
  HDMNET_REQUIRE_SHARED(shared);
  const auto pairs = real_pairs(shared);
  ASSERT_EQ(pairs.size(), 10u);
  IcpOptions o;
  o.num_threads = 2;
  for (const auto& p : pairs) {
    const PointCloud s = voxel_downsample(without_ground_and_ego(p.source), 0.2);
    const PointCloud t = voxel_downsample(without_ground_and_ego(p.target), 0.2);
    const RegistrationResult r = icp_point_to_plane_multiscale(s, t, p.T_gt, {1.0, 0.5, 0.3}, o);
    ASSERT_TRUE(r.valid) << p.name << ": " << r.message;
    const geometry::PairError e = geometry::evaluate_pair(r.T_target_source, p.T_gt);
    EXPECT_LT(e.rte_m, 0.02) << p.name;
    EXPECT_LT(e.rre_deg, 0.05) << p.name;
  }
}

// ... and on the evaluation's own input (0.3 m voxels, ground kept) it must stay within a few cm and about a tenth of
// a degree (the voxelised ground pulls the shortest pair by ~0.09 deg).
TEST(RealKitti, PointToPlaneFromGroundTruthStaysOnEvalInput) {
  HDMNET_REQUIRE_SHARED(shared);
  IcpOptions o;
  o.num_threads = 2;
  for (const auto& p : real_pairs(shared)) {
    const PointCloud s = voxel_downsample(p.source, 0.3);
    const PointCloud t = voxel_downsample(p.target, 0.3);
    const RegistrationResult r = icp_point_to_plane_multiscale(s, t, p.T_gt, {1.0, 0.5, 0.3}, o);
    ASSERT_TRUE(r.valid) << p.name << ": " << r.message;
    const geometry::PairError e = geometry::evaluate_pair(r.T_target_source, p.T_gt);
    EXPECT_LT(e.rte_m, 0.05) << p.name;
    EXPECT_LT(e.rre_deg, 0.15) << p.name;
    EXPECT_GT(r.confidence, 0.5) << p.name;
  }
}

}  // namespace
}  // namespace hdmnet
