#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "hdmnet/core/error.h"
#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/transform.h"

using namespace hdmnet;

TEST(PointCloud, SelectKeepsAttributesAligned) {
  PointCloud c;
  c.xyz = {{0, 0, 0}, {1, 2, 3}, {4, 5, 6}};
  c.intensity = {0.1f, 0.2f, 0.3f};
  c.ring = {7, 8, 9};
  const PointCloud s = c.select({2, 0, 2});
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.xyz[0], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(s.xyz[1], Eigen::Vector3f(0, 0, 0));
  EXPECT_FLOAT_EQ(s.intensity[0], 0.3f);
  EXPECT_EQ(s.ring[1], 7);
  EXPECT_EQ(s.ring[2], 9);
}

TEST(PointCloud, CheckConsistentNamesTheMismatch) {
  PointCloud c;
  c.xyz = {{0, 0, 0}, {1, 1, 1}};
  c.intensity = {1.f};
  try {
    c.check_consistent("cloud");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("1 intensities for 2 points"), std::string::npos) << e.what();
  }
}

TEST(PointCloud, NonFiniteCountAndRemoval) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  PointCloud c;
  c.xyz = {{0, 0, 0}, {nan, 0, 0}, {1, 1, 1}, {0, -inf, 0}};
  c.intensity = {1, 2, 3, 4};
  EXPECT_EQ(count_non_finite(c), 2u);
  const PointCloud f = remove_non_finite(c);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_FLOAT_EQ(f.intensity[1], 3.f);
  const geometry::Bounds b = compute_bounds(c);  // ignores the non-finite points
  EXPECT_EQ(b.min, Eigen::Vector3f(0, 0, 0));
  EXPECT_EQ(b.max, Eigen::Vector3f(1, 1, 1));
}

TEST(Transform, ThreeByFourRoundTripAndRowOrder) {
  const std::array<double, 12> rows = {0, -1, 0, 1.5, 1, 0, 0, -2, 0, 0, 1, 0.25};
  const Transform T = geometry::transform_from_3x4(rows);
  // A 90 degree yaw maps x onto y.
  EXPECT_TRUE((T * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(1.5, -1, 0.25)));
  EXPECT_EQ(geometry::transform_to_3x4(T), rows);
}

TEST(Transform, FromMatrixRejectsNonRigid) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M(0, 0) = 2;
  EXPECT_THROW(geometry::transform_from_matrix(M, "test"), Error);
  M = Eigen::Matrix4d::Identity();
  M(3, 0) = 1;
  EXPECT_THROW(geometry::transform_from_matrix(M, "test"), Error);
  M = Eigen::Matrix4d::Identity();
  M(2, 2) = -1;  // a reflection
  EXPECT_THROW(geometry::transform_from_matrix(M, "test"), Error);
}

TEST(Transform, YawPitchRollMatchesHandComputation) {
  const Eigen::Matrix3d R = geometry::rotation_from_ypr(M_PI / 2, 0, 0);
  EXPECT_TRUE((R * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  const Eigen::Matrix3d P = geometry::rotation_from_ypr(0, M_PI / 2, 0);
  EXPECT_TRUE((P * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12));
}

TEST(Transform, TransformedCloud) {
  PointCloud c;
  c.xyz = {{1, 0, 0}};
  c.ring = {3};
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(M_PI / 2, 0, 0);
  T.translation() = Eigen::Vector3d(0, 0, 1);
  const PointCloud t = transformed(c, T);
  EXPECT_TRUE(t.xyz[0].isApprox(Eigen::Vector3f(0, 1, 1), 1e-6f));
  EXPECT_EQ(t.ring[0], 3);
}
