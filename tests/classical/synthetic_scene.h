// A small structured outdoor scene for registration tests: a ground plane, building facades, parked "cars"
// (boxes), poles and round bushes, sampled at random surface points with a fixed density. Two samplings of the same
// scene differ point by point, as two LiDAR scans do.
#pragma once

#include <cmath>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet::test {

/// Points per square metre of surface: enough that every 0.3 m voxel on a surface is occupied.
constexpr double kSceneDensity = 40.0;

inline PointCloud structured_scene(uint64_t seed, double noise_m = 0.02) {
  Rng layout(7);  // the scene's layout is fixed; `seed` only changes where the points fall
  Rng rng(seed);
  PointCloud c;
  auto add = [&](const Eigen::Vector3d& p) {
    c.xyz.push_back((p + noise_m * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal())).cast<float>());
  };
  auto count = [](double area_m2) { return static_cast<int>(area_m2 * kSceneDensity); };
  const double ground_z = -1.7;
  // Ground, 40 x 40 m, slightly tilted.
  for (int i = 0; i < count(1600) / 4; ++i) {  // a quarter of the density: a scan's ground is sparse away from it
    const double x = rng.uniform(-20, 20), y = rng.uniform(-20, 20);
    add({x, y, ground_z + 0.01 * x});
  }
  // Boxes (facades and cars), their walls and roof: centre, half sizes, yaw.
  struct Box {
    double x, y, hx, hy, h, yaw;
  };
  std::vector<Box> boxes = {
      {14, 10, 5, 3, 8, 0.0}, {-15, 9, 4, 6, 10, 0.4}, {-10, -16, 7, 2, 6, -0.3}, {16, -12, 3, 3, 12, 0.8}};
  for (int k = 0; k < 14; ++k)  // cars: ~4.2 x 1.8 x 1.5 m at random spots and headings
    boxes.push_back({layout.uniform(-18, 18), layout.uniform(-18, 18), 2.1, 0.9, 1.5, layout.uniform(-M_PI, M_PI)});
  for (const Box& b : boxes) {
    const double cy = std::cos(b.yaw), sy = std::sin(b.yaw);
    auto place = [&](double lx, double ly, double z) {
      add({b.x + cy * lx - sy * ly, b.y + sy * lx + cy * ly, ground_z + z});
    };
    for (int i = 0; i < count(4 * b.hx * b.h); ++i)
      place(rng.uniform(-b.hx, b.hx), (i % 2 ? 1 : -1) * b.hy, rng.uniform(0, b.h));
    for (int i = 0; i < count(4 * b.hy * b.h); ++i)
      place((i % 2 ? 1 : -1) * b.hx, rng.uniform(-b.hy, b.hy), rng.uniform(0, b.h));
    if (b.h < 3)  // car roofs (building roofs are out of a scanner's sight)
      for (int i = 0; i < count(4 * b.hx * b.hy); ++i) place(rng.uniform(-b.hx, b.hx), rng.uniform(-b.hy, b.hy), b.h);
  }
  // Poles of several radii and heights.
  for (int k = 0; k < 20; ++k) {
    const double x = layout.uniform(-19, 19), y = layout.uniform(-19, 19);
    const double r = layout.uniform(0.08, 0.3), h = layout.uniform(2.5, 7);
    for (int i = 0; i < count(2 * M_PI * r * h) + 200; ++i) {
      const double a = rng.uniform(0, 2 * M_PI);
      add({x + r * std::cos(a), y + r * std::sin(a), ground_z + rng.uniform(0, h)});
    }
  }
  // Bushes: spheres of radius 0.5-1.5 m resting on the ground.
  for (int k = 0; k < 10; ++k) {
    const double r = layout.uniform(0.5, 1.5);
    const Eigen::Vector3d centre(layout.uniform(-19, 19), layout.uniform(-19, 19), ground_z + r);
    for (int i = 0; i < count(4 * M_PI * r * r); ++i) {
      const Eigen::Vector3d d(rng.normal(), rng.normal(), rng.normal());
      add(centre + r * d.normalized());
    }
  }
  return c;
}

/// Source and target of a known T_target_source: the target is one sampling of the scene, the source another
/// sampling moved into the source frame (p_source = T^-1 p_scene). Both voxelised at 0.3 m and sampled to at most
/// 16384 points, as the evaluation prepares real scans.
struct SyntheticPair {
  PointCloud source, target;
  Transform T_target_source;
};
inline SyntheticPair synthetic_pair(const Transform& T_target_source, uint64_t seed = 1) {
  SyntheticPair p;
  p.T_target_source = T_target_source;
  geometry::PreprocessOptions po;
  po.seed = seed;
  p.target = preprocess(structured_scene(seed), po);
  po.seed = seed + 1;
  p.source = preprocess(transformed(structured_scene(seed + 100), T_target_source.inverse()), po);
  return p;
}

inline Transform make_transform(double yaw_deg, double pitch_deg, double roll_deg, double x, double y, double z) {
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(yaw_deg * M_PI / 180, pitch_deg * M_PI / 180, roll_deg * M_PI / 180);
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

}  // namespace hdmnet::test
