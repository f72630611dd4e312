// The point cloud of the whole project: xyz float32 with optional per-point intensity and ring.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace hdmnet::geometry {

/// A LiDAR scan. `xyz` is always set; `intensity` and `ring` are either empty or one value per point.
/// Eigen::Vector3f is 12 packed bytes, so `xyz.data()` is an N x 3 row-major float array (for nanoflann and
/// for wrapping as a tensor without a copy).
struct PointCloud {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<float> intensity;  ///< reflectance / intensity; empty when the source had none
  std::vector<uint16_t> ring;    ///< laser (beam) index; empty when the source had none

  std::size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool has_intensity() const { return !intensity.empty(); }
  bool has_ring() const { return !ring.empty(); }

  void reserve(std::size_t n, bool with_intensity, bool with_ring);
  /// Copies point `i` of `other` (with whatever attributes this cloud carries) onto the end.
  void push_back_from(const PointCloud& other, std::size_t i);
  /// The points at `indices`, in that order, attributes included.
  PointCloud select(const std::vector<std::size_t>& indices) const;

  /// Throws hdmnet::Error when the attribute arrays do not match the point count.
  void check_consistent(const std::string& what) const;
};

/// Number of points with a NaN or infinite coordinate.
std::size_t count_non_finite(const PointCloud& cloud);
/// The cloud without its non-finite points (attributes kept aligned).
PointCloud remove_non_finite(const PointCloud& cloud);

/// Axis-aligned bounds of the finite points; min > max when there are none.
struct Bounds {
  Eigen::Vector3f min;
  Eigen::Vector3f max;
};
Bounds compute_bounds(const PointCloud& cloud);

}  // namespace hdmnet::geometry

namespace hdmnet {
/// The scan type of every layer and of the method API, so hdmnet:: names it too.
using geometry::PointCloud;
}  // namespace hdmnet
