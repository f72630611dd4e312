// Ray casting against triangle meshes with Embree 3: a static scene built once (the world of one sequence) and
// small per-sweep dynamic scenes (moving cars and pedestrians) whose triangles move linearly during the sweep
// (Embree's motion blur), so that a ray's `time` sees each object where it was when that ray was fired.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "hdmnet/sim/mesh.h"

namespace hdmnet::sim {

struct Ray {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  Eigen::Vector3f direction = Eigen::Vector3f::UnitX();  ///< unit length, so hit distances are metres
  float tfar_m = std::numeric_limits<float>::infinity();
  float time = 0.5f;  ///< in [0, 1]: position within the motion interval of the dynamic scene
};

struct Hit {
  float distance_m = std::numeric_limits<float>::infinity();  ///< infinity when nothing was hit
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();           ///< unit geometric normal, facing the ray's origin
  Material material = Material::kAsphalt;
  float albedo_scale = 1.0f;
  bool dynamic = false;  ///< hit a moving object
  bool valid() const { return distance_m < std::numeric_limits<float>::infinity(); }
};

/// A scene of moving triangles: each vertex at the start (time 0) and the end (time 1) of the motion interval.
class DynamicScene;

/// An Embree device and the static scene. Building is single-threaded inside Embree so that the BVH, and hence
/// which of two coincident triangles a ray reports, does not depend on thread scheduling (byte-identical output);
/// intersect() is thread-safe and callers parallelise over sweeps.
class RayCaster {
 public:
  /// Builds the static scene from `mesh` (which may be empty). Throws hdmnet::Error on Embree failures.
  explicit RayCaster(const TriangleMesh& static_mesh);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// A dynamic scene whose vertices move from `at_start` to `at_end` (same topology and materials).
  std::unique_ptr<DynamicScene> build_dynamic(const TriangleMesh& at_start, const TriangleMesh& at_end) const;

  /// Closest hit of each ray within [0, tfar] against the static scene and, when given, the dynamic one.
  void intersect(const std::vector<Ray>& rays, std::vector<Hit>& hits, const DynamicScene* dynamic = nullptr) const;

  std::size_t num_static_triangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class DynamicScene {
 public:
  ~DynamicScene();
  std::size_t num_triangles() const;

 private:
  friend class RayCaster;
  DynamicScene();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hdmnet::sim
