#include <gtest/gtest.h>

#include <cmath>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/kabsch.h"
#include "hdmnet/geometry/plane_fit.h"

using namespace hdmnet;

namespace {
Transform random_transform(Rng& rng) {
  // Random unit quaternion (uniform on SO(3)) and a translation of up to 20 m.
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  q.normalize();
  Transform T = Transform::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = Eigen::Vector3d(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-20, 20));
  return T;
}
std::vector<Eigen::Vector3d> random_points(Rng& rng, std::size_t n) {
  std::vector<Eigen::Vector3d> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-5, 5));
  return p;
}
}  // namespace

TEST(Kabsch, RecoversRandomTransformsTo1e9) {
  Rng rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const Transform T = random_transform(rng);
    const auto x = random_points(rng, 3 + trial % 50);
    std::vector<Eigen::Vector3d> y;
    for (const auto& p : x) y.push_back(T * p);
    const geometry::KabschResult r = geometry::kabsch(x, y);
    ASSERT_TRUE(r.valid);
    EXPECT_LT((r.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    EXPECT_NEAR(r.T_target_source.linear().determinant(), 1.0, 1e-12);
  }
}

TEST(Kabsch, WeightsSelectTheInliers) {
  Rng rng(7);
  const Transform T = random_transform(rng);
  const auto x = random_points(rng, 100);
  std::vector<Eigen::Vector3d> y;
  std::vector<double> w;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const bool outlier = i % 3 == 0;
    y.push_back(outlier ? Eigen::Vector3d(rng.uniform(-50, 50), rng.uniform(-50, 50), 0) : T * x[i]);
    w.push_back(outlier ? 0.0 : 0.5 + rng.uniform01());  // un-normalised weights
  }
  const geometry::KabschResult r = geometry::weighted_kabsch(x, y, w);
  ASSERT_TRUE(r.valid);
  EXPECT_LT((r.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  // Unweighted, the outliers pull the estimate away.
  EXPECT_GT((geometry::kabsch(x, y).T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(Kabsch, MatchesHandComputedWeightedCentroidCase) {
  // Two points with weights 3:1 and a pure translation: t = weighted mean of (y - x).
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {1, 0, 0}};
  const std::vector<Eigen::Vector3d> y = {{1, 2, 3}, {2, 2, 3}};
  const geometry::KabschResult r = geometry::weighted_kabsch(x, y, {3.0, 1.0});
  ASSERT_TRUE(r.valid);
  EXPECT_TRUE(r.T_target_source.translation().isApprox(Eigen::Vector3d(1, 2, 3), 1e-12));
  // Collinear input: the rotation about the line is undetermined, but the result is a proper rotation fitting it.
  EXPECT_NEAR(r.T_target_source.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT((r.T_target_source * x[1] - y[1]).norm(), 1e-12);
}

TEST(Kabsch, PlanarInputGivesAProperRotation) {
  // Coplanar points make the smallest singular value zero; the reflection guard must keep det(R) = +1.
  Rng rng(3);
  const Transform T = random_transform(rng);
  std::vector<Eigen::Vector3d> x, y;
  for (int i = 0; i < 30; ++i) {
    x.emplace_back(rng.uniform(-10, 10), rng.uniform(-10, 10), 0.0);
    y.push_back(T * x.back());
  }
  const geometry::KabschResult r = geometry::kabsch(x, y);
  ASSERT_TRUE(r.valid);
  EXPECT_NEAR(r.T_target_source.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT((r.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Kabsch, DegenerateInputIsReportedNotHidden) {
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const geometry::KabschResult zero = geometry::weighted_kabsch(x, x, {0, 0, 0});
  EXPECT_FALSE(zero.valid);
  EXPECT_NE(zero.reason.find("sum to zero"), std::string::npos);
  EXPECT_TRUE(zero.T_target_source.isApprox(Transform::Identity()));
  EXPECT_FALSE(geometry::weighted_kabsch({}, {}, {}).valid);
  // A single weighted point: translation only.
  const geometry::KabschResult one = geometry::weighted_kabsch(x, {{5, 0, 0}, {0, 0, 0}, {0, 0, 0}}, {1, 0, 0});
  ASSERT_TRUE(one.valid);
  EXPECT_TRUE((one.T_target_source * x[0]).isApprox(Eigen::Vector3d(5, 0, 0)));
}

TEST(Kabsch, BadArgumentsThrow) {
  const std::vector<Eigen::Vector3d> x = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_THROW(geometry::weighted_kabsch(x, x, {1.0}), Error);
  EXPECT_THROW(geometry::weighted_kabsch(x, x, {1.0, -1.0}), Error);
  EXPECT_THROW(geometry::weighted_kabsch(x, x, {1.0, std::nan("")}), Error);
  EXPECT_THROW(geometry::weighted_kabsch(x, {{0, 0, 0}, {std::nan(""), 0, 0}}, {1.0, 1.0}), Error);
}

TEST(PlaneFit, RecoversATiltedPlaneFromAChosenSubsetOfPoints) {
  // Points on z = 0.5 x - 0.25 y + 1 (normal (-0.5, 0.25, 1) normalised), plus one far outlier left out by the
  // indices: the fit sees only the points it is given.
  std::vector<Eigen::Vector3f> pts;
  std::vector<uint32_t> on_plane;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      const float x = static_cast<float>(i), y = static_cast<float>(j);
      on_plane.push_back(static_cast<uint32_t>(pts.size()));
      pts.emplace_back(x, y, 0.5f * x - 0.25f * y + 1.0f);
    }
  pts.emplace_back(0.0f, 0.0f, 50.0f);
  const geometry::PlaneFit f = geometry::fit_plane(pts, on_plane);
  const Eigen::Vector3d expected = Eigen::Vector3d(-0.5, 0.25, 1.0).normalized();
  EXPECT_NEAR(std::abs(f.normal.dot(expected)), 1.0, 1e-9);
  EXPECT_NEAR(f.normal.norm(), 1.0, 1e-12);
  EXPECT_TRUE(f.centroid.isApprox(Eigen::Vector3d(2.0, 1.5, 0.5 * 2.0 - 0.25 * 1.5 + 1.0), 1e-9));
}
