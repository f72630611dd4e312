// The Embree ray caster against analytic intersections: a plane, a box, a moving quad.
#include <gtest/gtest.h>

#include <cmath>

#include "hdmnet/core/error.h"
#include "hdmnet/sim/raycaster.h"

using namespace hdmnet;
using namespace hdmnet::sim;

namespace {

Ray ray(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tfar = 1e4f, float time = 0.5f) {
  Ray r;
  r.origin = o;
  r.direction = d.normalized();
  r.tfar_m = tfar;
  r.time = time;
  return r;
}

// Slab intersection of a ray with an axis-aligned box: the entry distance and the axis of the entry face.
double slab(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
            int* axis) {
  double t0 = -1e18, t1 = 1e18;
  for (int k = 0; k < 3; ++k) {
    double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    if (a > t0) {
      t0 = a;
      *axis = k;
    }
    t1 = std::min(t1, b);
  }
  return t0 <= t1 && t0 > 0 ? t0 : -1.0;
}

}  // namespace

TEST(RayCaster, PlaneMatchesAnalyticDistances) {
  TriangleMesh m;
  m.add_quad({-500, -500, 0}, {500, -500, 0}, {500, 500, 0}, {-500, 500, 0}, Material::kAsphalt, 0.8f);
  RayCaster rc(m);
  std::vector<Ray> rays;
  std::vector<double> expected;
  const double h = 1.93;
  for (double el = -25.0; el <= -1.0; el += 2.0)
    for (double az = -180.0; az < 180.0; az += 37.0) {
      const double e = el * M_PI / 180, a = az * M_PI / 180;
      rays.push_back(
          ray({0.3f, -0.2f, static_cast<float>(h)},
              Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)).cast<float>()));
      expected.push_back(h / -std::sin(e));
    }
  rays.push_back(ray({0, 0, 1}, {0, 0, 1}));  // up: the sky
  std::vector<Hit> hits;
  rc.intersect(rays, hits);
  ASSERT_EQ(hits.size(), rays.size());
  for (std::size_t i = 0; i + 1 < rays.size(); ++i) {
    ASSERT_TRUE(hits[i].valid()) << i;
    EXPECT_NEAR(hits[i].distance_m, expected[i], 1e-4 * expected[i]) << i;
    EXPECT_NEAR(hits[i].normal.z(), 1.0f, 1e-5);
    EXPECT_EQ(hits[i].material, Material::kAsphalt);
    EXPECT_FLOAT_EQ(hits[i].albedo_scale, 0.8f);
    EXPECT_FALSE(hits[i].dynamic);
  }
  EXPECT_FALSE(hits.back().valid());
}

TEST(RayCaster, BoxMatchesSlabIntersections) {
  const Eigen::Vector3d lo(2, -1, -0.5), hi(4, 1.5, 2);
  TriangleMesh m;
  m.add_box(Transform(Eigen::Translation3d(0.5 * (lo + hi))), 0.5 * (hi - lo), Material::kFacade, 1.0f, true);
  RayCaster rc(m);
  EXPECT_EQ(rc.num_static_triangles(), 12u);
  std::vector<Ray> rays;
  std::vector<Eigen::Vector3d> dirs;
  for (double y = -1.8; y <= 2.3; y += 0.3)
    for (double z = -1.0; z <= 2.5; z += 0.35) {
      const Eigen::Vector3d d = Eigen::Vector3d(3.0, y, z).normalized();
      dirs.push_back(d);
      rays.push_back(ray({0, 0, 0}, d.cast<float>()));
    }
  std::vector<Hit> hits;
  rc.intersect(rays, hits);
  int hit_count = 0, miss_count = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    int axis = -1;
    const double t = slab(Eigen::Vector3d::Zero(), dirs[i], lo, hi, &axis);
    (void)axis;
    if (t < 0) {
      EXPECT_FALSE(hits[i].valid()) << "ray " << i << " should miss";
      ++miss_count;
      continue;
    }
    ++hit_count;
    ASSERT_TRUE(hits[i].valid()) << "ray " << i;
    EXPECT_NEAR(hits[i].distance_m, t, 1e-4);
    // The normal is a face normal facing the ray, and the hit lies on that face's plane.
    int k = 0;
    hits[i].normal.cwiseAbs().maxCoeff(&k);
    EXPECT_NEAR(std::abs(hits[i].normal[k]), 1.0, 1e-5);
    EXPECT_LT(hits[i].normal.dot(dirs[i].cast<float>()), 0.0f);
    const Eigen::Vector3d p = hits[i].distance_m * dirs[i];
    EXPECT_LT(std::min(std::abs(p[k] - lo[k]), std::abs(p[k] - hi[k])), 1e-4) << "ray " << i;
  }
  EXPECT_GT(hit_count, 20);
  EXPECT_GT(miss_count, 20);
}

TEST(RayCaster, TfarLimitsTheSearch) {
  TriangleMesh m;
  m.add_quad({10, -5, -5}, {10, 5, -5}, {10, 5, 5}, {10, -5, 5}, Material::kConcrete);
  RayCaster rc(m);
  std::vector<Hit> hits;
  rc.intersect({ray({0, 0, 0}, {1, 0, 0}, 9.99f), ray({0, 0, 0}, {1, 0, 0}, 10.01f)}, hits);
  EXPECT_FALSE(hits[0].valid());
  ASSERT_TRUE(hits[1].valid());
  EXPECT_NEAR(hits[1].distance_m, 10.0f, 1e-4);
}

TEST(RayCaster, MovingQuadIsHitWhereItIsAtTheRayTime) {
  TriangleMesh wall;
  wall.add_quad({20, -5, -5}, {20, 5, -5}, {20, 5, 5}, {20, -5, 5}, Material::kFacade);
  RayCaster rc(wall);
  TriangleMesh start, end;
  start.add_quad({5, -1, -1}, {5, 1, -1}, {5, 1, 1}, {5, -1, 1}, Material::kCarBody);
  end = start;
  end.transform(Transform(Eigen::Translation3d(2, 0, 0)));  // 5 m -> 7 m over the interval
  const auto dyn = rc.build_dynamic(start, end);
  EXPECT_EQ(dyn->num_triangles(), 2u);
  std::vector<Hit> hits;
  rc.intersect({ray({0, 0, 0}, {1, 0, 0}, 1e4f, 0.0f), ray({0, 0, 0}, {1, 0, 0}, 1e4f, 0.5f),
                ray({0, 0, 0}, {1, 0, 0}, 1e4f, 1.0f), ray({0, 0, 0}, {1, 0.2f, 0}, 1e4f, 0.5f)},
               hits, dyn.get());
  EXPECT_NEAR(hits[0].distance_m, 5.0f, 1e-4);
  EXPECT_NEAR(hits[1].distance_m, 6.0f, 1e-4);
  EXPECT_NEAR(hits[2].distance_m, 7.0f, 1e-4);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(hits[i].dynamic);
    EXPECT_EQ(hits[i].material, Material::kCarBody);
  }
  // Past the moving quad's edge: the static wall, at 20 / cos.
  EXPECT_FALSE(hits[3].dynamic);
  EXPECT_EQ(hits[3].material, Material::kFacade);
  EXPECT_NEAR(hits[3].distance_m, 20.0 * std::sqrt(1.0 + 0.04), 1e-3);
  // Without the dynamic scene the wall is hit.
  rc.intersect({ray({0, 0, 0}, {1, 0, 0})}, hits);
  EXPECT_NEAR(hits[0].distance_m, 20.0f, 1e-4);
}

TEST(RayCaster, RejectsMismatchedMotionMeshes) {
  RayCaster rc(TriangleMesh{});
  TriangleMesh a, b;
  a.add_quad({0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, Material::kCarBody);
  b.add_box(Transform::Identity(), {1, 1, 1}, Material::kCarBody);
  EXPECT_THROW(rc.build_dynamic(a, b), Error);
}
