#include "open3d_util.h"

#include <omp.h>

#include <cmath>
#include <cstring>

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/utility/Logging.h>

#include "hdmnet/classical/registry.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"

namespace hdmnet::classical_detail {

std::shared_ptr<open3d::geometry::PointCloud> to_open3d(const PointCloud& cloud, const std::string& what) {
  if (cloud.empty()) throw Error(what + " is empty: registration needs at least one point");
  auto out = std::make_shared<open3d::geometry::PointCloud>();
  out->points_.reserve(cloud.size());
  for (const auto& p : cloud.xyz) out->points_.push_back(p.cast<double>());
  return out;
}

void estimate_normals(open3d::geometry::PointCloud& cloud, double radius_m, int max_nn) {
  cloud.EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(radius_m, max_nn));
  cloud.OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
}

ScopedOpenMPThreads::ScopedOpenMPThreads(int num_threads) : previous_threads_(omp_get_max_threads()) {
  if (num_threads > 0) omp_set_num_threads(num_threads);
}

ScopedOpenMPThreads::~ScopedOpenMPThreads() { omp_set_num_threads(previous_threads_); }

std::unique_lock<std::mutex> open3d_random_turn() {
  static std::mutex m;
  return std::unique_lock<std::mutex>(m);
}

int content_seed(const PointCloud& source, const PointCloud& target, uint64_t seed) {
  uint64_t h = kFnv1aOffset ^ seed;  // over both clouds' coordinates
  for (const PointCloud* c : {&source, &target}) h = fnv1a(c->xyz.data(), c->xyz.size() * sizeof(Eigen::Vector3f), h);
  return static_cast<int>((h ^ (h >> 32)) & 0x7fffffff);
}

void check_positive(double value, const char* name) {
  if (!(value > 0) || !std::isfinite(value))
    throw Error(std::string(name) + " must be a positive number, got " + std::to_string(value));
}

}  // namespace hdmnet::classical_detail

namespace hdmnet {
void quiet_open3d_logging() { open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error); }
}  // namespace hdmnet
