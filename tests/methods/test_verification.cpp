// The verification after every estimate, on synthetic scenes whose answers are known by hand: the overlap equals a
// brute-force count, a corridor (ground and two walls along x) leaves x unconstrained while a room's corner constrains
// every direction alike, a shift along the corridor fits as well as the estimate, and a failing valid result is
// declined with the reason.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/methods/verification.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "test_util.h"

using namespace hdmnet;

namespace {

// Points on the plane through `origin` spanned by u and v, uniformly in [0, a] x [0, b].
void add_plane(PointCloud& c, Rng& rng, const Eigen::Vector3d& origin, const Eigen::Vector3d& u,
               const Eigen::Vector3d& v, double a, double b, int n) {
  for (int i = 0; i < n; ++i)
    c.xyz.push_back((origin + rng.uniform01() * a * u + rng.uniform01() * b * v).cast<float>());
}

// A corridor 40 m long along x: the ground and two walls 8 m apart.
PointCloud corridor(uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  add_plane(c, rng, {-20, -4, 0}, X, Y, 40, 8, 6000);
  add_plane(c, rng, {-20, -4, 0}, X, Z, 40, 3, 3000);
  add_plane(c, rng, {-20, 4, 0}, X, Z, 40, 3, 3000);
  return c;
}

// The corner of a room: three orthogonal walls, as many points on each.
PointCloud corner(uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  add_plane(c, rng, {0, 0, 0}, X, Y, 10, 10, 4000);
  add_plane(c, rng, {0, 0, 0}, X, Z, 10, 10, 4000);
  add_plane(c, rng, {0, 0, 0}, Y, Z, 10, 10, 4000);
  return c;
}

Transform shift(double x, double y, double z) {
  Transform T = Transform::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

}  // namespace

TEST(Verification, OverlapEqualsABruteForceCount) {
  const PointCloud target = corner(1);
  PointCloud source = corner(2);
  VerificationOptions o;
  o.source_points = source.size();  // every point, so that the count is over the whole cloud
  for (const Transform& T : {Transform::Identity(), shift(0.4, 0.3, 0), shift(3, 0, 0)}) {
    std::size_t near = 0;
    for (const auto& p : source.xyz) {
      const Eigen::Vector3d q = T * p.cast<double>();
      double best = 1e30;
      for (const auto& t : target.xyz) best = std::min(best, (t.cast<double>() - q).squaredNorm());
      if (best <= o.inlier_distance_m * o.inlier_distance_m) ++near;
    }
    const Verification v = verify_registration(source, target, T, o);
    // (the method moves points in float, the count in double: a point on the boundary may differ)
    EXPECT_NEAR(v.overlap, static_cast<double>(near) / static_cast<double>(source.size()), 2.0 / source.size());
  }
}

TEST(Verification, ACorridorLeavesItsLengthUnconstrainedARoomsCornerNothing) {
  const Verification c = verify_registration(corridor(1), corridor(2), Transform::Identity(), {});
  // By hand: ground normals z, wall normals y, none along x: A = diag(0, ~1/2, ~1/2), weakest along x.
  EXPECT_LT(c.constraint, 0.01);
  EXPECT_GT(std::abs(c.weakest_direction.x()), 0.99) << c.weakest_direction.transpose();
  // Three walls with as many points each: A = I / 3.
  const Verification r = verify_registration(corner(1), corner(2), Transform::Identity(), {});
  EXPECT_NEAR(r.constraint, 1.0 / 3, 0.03);
}

TEST(Verification, AShiftAlongTheCorridorFitsAsWellAndIsDeclined) {
  const PointCloud source = corridor(1), target = corridor(2);
  VerificationOptions o;
  o.max_slip_ratio = 0.9;
  o.turn_step_deg = 0;
  const Verification v = verify_registration(source, target, Transform::Identity(), o);
  // A shift of s metres along x moves s / 40 of the corridor past its end: ratio 1 - 2/40 at the first 2 m.
  EXPECT_NEAR(v.slip_ratio, 1 - 2.0 / 40, 0.03);
  EXPECT_NEAR(std::abs(v.slip_m), 2.0, 1e-9);
  EXPECT_NE(v.reason.find("ambiguous"), std::string::npos) << v.reason;
  EXPECT_TRUE(std::isnan(v.turn_ratio) || v.turn_ratio == 0);

  // In the corner, a shift of 2 m along any direction leaves much of it unmatched: no slip.
  const Verification k = verify_registration(corner(1), corner(2), Transform::Identity(), o);
  EXPECT_LT(k.slip_ratio, 0.9);
}

TEST(Verification, AWrongEstimateOverlapsLessAndAFailingValidResultIsDeclined) {
  const PointCloud source = corner(1), target = corner(2);
  VerificationOptions o;
  o.min_overlap = 0.5;
  const Verification right = verify_registration(source, target, Transform::Identity(), o);
  EXPECT_GT(right.overlap, 0.9);
  EXPECT_TRUE(right.reason.empty()) << right.reason;
  // The corner turned by 180 deg about z overlaps only along the one axis the two share.
  Transform half = Transform::Identity();
  half.linear() = geometry::rotation_from_ypr(M_PI, 0, 0);
  const Verification wrong = verify_registration(source, target, half, o);
  EXPECT_LT(wrong.overlap, 0.5);
  EXPECT_NE(wrong.reason.find("overlap"), std::string::npos) << wrong.reason;
  // Turned by -180 deg from there, the right answer fits better: the turn test sees it.
  EXPECT_GT(wrong.turn_ratio, 1.5);
  EXPECT_NEAR(std::abs(wrong.turn_deg), 180, 1e-9);

  RegistrationResult r;
  r.valid = true;
  r.T_target_source = half;
  r.message = "network";
  verify_result(r, source, target, o);
  EXPECT_FALSE(r.valid);
  EXPECT_TRUE(r.declined);
  EXPECT_NE(r.message.find("verification: the scans overlap by"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("(network)"), std::string::npos) << r.message;
  EXPECT_GT(r.timings.verification_ms, 0.0);

  RegistrationResult none;  // no estimate: nothing to verify
  none.message = "failed";
  verify_result(none, source, target, o);
  EXPECT_FALSE(none.verification.measured);
  EXPECT_EQ(none.message, "failed");
}

TEST(Verification, BadInputIsAnError) {
  EXPECT_THROW(verify_registration(PointCloud(), corner(1), Transform::Identity(), {}), Error);
  VerificationOptions o;
  o.inlier_distance_m = 0;
  EXPECT_THROW(verify_registration(corner(1), corner(2), Transform::Identity(), o), Error);
}

TEST(Verification, AModelsOwnThresholdsReplaceTheShippedOnesAndOneItLeavesOutDeclinesNothing) {
  const std::string shipped = std::string(HDMNET_SOURCE_DIR) + "/models/hdmnet_kitti.pt";
  if (!std::filesystem::exists(shipped)) GTEST_SKIP() << "no shipped model at " << shipped;
  const hdmnet::test::TempDir dir;
  model::write_checkpoint_with_metadata(shipped, dir.file("own.pt"), model::kVerificationMetadataKey,
                                        R"({"min_overlap": 0.31, "max_turn_ratio": 0.9, "estimates": 40})");
  const VerificationOptions own = VerificationOptions::for_model(dir.file("own.pt"));
  EXPECT_DOUBLE_EQ(own.min_overlap, 0.31);
  EXPECT_DOUBLE_EQ(own.max_turn_ratio, 0.9);
  EXPECT_TRUE(std::isinf(own.max_slip_ratio));
  EXPECT_EQ(own.min_constraint, 0.0);
  // Without thresholds of its own (the shipped model), and without a model: the shipped calibration.
  const VerificationOptions shipped_o = VerificationOptions::for_model(shipped),
                            none = VerificationOptions::for_model("");
  const VerificationOptions calibrated = VerificationOptions::calibrated();
  for (const VerificationOptions& o : {shipped_o, none}) {
    EXPECT_EQ(o.min_overlap, calibrated.min_overlap);
    EXPECT_EQ(o.max_slip_ratio, calibrated.max_slip_ratio);
    EXPECT_EQ(o.max_turn_ratio, calibrated.max_turn_ratio);
    EXPECT_EQ(o.min_constraint, calibrated.min_constraint);
  }
  // The method options: verify=on takes the config's model's thresholds; an explicit one wins.
  MethodConfig c;
  c.settings = {{"model", dir.file("own.pt")}, {"verify_max_turn_ratio", "0.7"}};
  VerificationOptions read;
  EXPECT_TRUE(read_verification(c, read));
  EXPECT_DOUBLE_EQ(read.min_overlap, 0.31);
  EXPECT_DOUBLE_EQ(read.max_turn_ratio, 0.7);
  EXPECT_THROW(VerificationOptions::for_model(dir.file("missing.pt")), FileError);
}
