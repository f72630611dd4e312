// Internal to hdmnet_classical: conversions to Open3D and the scoped thread / log settings every call uses.
#pragma once

#include <memory>
#include <string>

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/utility/Logging.h>

#include "hdmnet/classical/features.h"
#include "hdmnet/core/point_cloud.h"

namespace hdmnet::classical_detail {

/// The xyz of `cloud` as an Open3D cloud (double precision; attributes dropped). Throws Error naming `what` when the
/// cloud is empty.
std::shared_ptr<open3d::geometry::PointCloud> to_open3d(const PointCloud& cloud, const std::string& what);

/// Normals from neighbours within `radius_m` (at most `max_nn`), oriented towards the sensor at the origin of the
/// scan's own frame so that the same surface gets the same sign in both scans (FPFH depends on it).
void estimate_normals(open3d::geometry::PointCloud& cloud, double radius_m, int max_nn);

/// FPFH of an Open3D cloud (normals estimated and oriented inside, as compute_fpfh does).
std::shared_ptr<open3d::pipelines::registration::Feature> fpfh(open3d::geometry::PointCloud& cloud,
                                                               const FpfhOptions& options);

/// For the duration of one call: OpenMP runs `num_threads` threads (0 = leave as is) and Open3D logs only errors
/// (its warnings such as "too few correspondences" become our result messages instead). Both are restored after.
class ScopedOpen3DSettings {
 public:
  explicit ScopedOpen3DSettings(int num_threads);
  ~ScopedOpen3DSettings();
  ScopedOpen3DSettings(const ScopedOpen3DSettings&) = delete;
  ScopedOpen3DSettings& operator=(const ScopedOpen3DSettings&) = delete;

 private:
  int previous_threads_ = 0;
  open3d::utility::VerbosityLevel previous_verbosity_;
};

/// A 32-bit seed derived from the content of both clouds and a user seed: deterministic per pair and independent of
/// the order in which pairs are processed (so that sharded and resumed runs give the same answers).
int content_seed(const PointCloud& source, const PointCloud& target, uint64_t seed);

void check_positive(double value, const char* name);

}  // namespace hdmnet::classical_detail
