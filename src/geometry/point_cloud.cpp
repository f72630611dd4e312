#include "hdmnet/geometry/point_cloud.h"

#include <cmath>
#include <limits>

#include "hdmnet/core/error.h"

namespace hdmnet::geometry {

void PointCloud::reserve(std::size_t n, bool with_intensity, bool with_ring) {
  xyz.reserve(n);
  if (with_intensity) intensity.reserve(n);
  if (with_ring) ring.reserve(n);
}

void PointCloud::push_back_from(const PointCloud& other, std::size_t i) {
  xyz.push_back(other.xyz[i]);
  if (other.has_intensity()) intensity.push_back(other.intensity[i]);
  if (other.has_ring()) ring.push_back(other.ring[i]);
}

PointCloud PointCloud::select(const std::vector<std::size_t>& indices) const {
  PointCloud out;
  out.reserve(indices.size(), has_intensity(), has_ring());
  for (std::size_t i : indices) out.push_back_from(*this, i);
  return out;
}

void PointCloud::check_consistent(const std::string& what) const {
  if (has_intensity() && intensity.size() != xyz.size())
    throw Error(what + ": " + std::to_string(intensity.size()) + " intensities for " + std::to_string(xyz.size()) +
                " points");
  if (has_ring() && ring.size() != xyz.size())
    throw Error(what + ": " + std::to_string(ring.size()) + " ring values for " + std::to_string(xyz.size()) +
                " points");
}

static bool finite(const Eigen::Vector3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

std::size_t count_non_finite(const PointCloud& cloud) {
  std::size_t n = 0;
  for (const auto& p : cloud.xyz) n += finite(p) ? 0 : 1;
  return n;
}

PointCloud remove_non_finite(const PointCloud& cloud) {
  PointCloud out;
  out.reserve(cloud.size(), cloud.has_intensity(), cloud.has_ring());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (finite(cloud.xyz[i])) out.push_back_from(cloud, i);
  return out;
}

Bounds compute_bounds(const PointCloud& cloud) {
  Bounds b{Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()),
           Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity())};
  for (const auto& p : cloud.xyz) {
    if (!finite(p)) continue;
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  }
  return b;
}

}  // namespace hdmnet::geometry
