// Internal to hdmnet_classical: conversions to Open3D and the scoped thread / log settings every call uses.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>

#include "hdmnet/classical/features.h"
#include "hdmnet/geometry/point_cloud.h"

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

/// For the duration of one call: Open3D's OpenMP loops run `num_threads` threads (0 = leave as is), restored after.
/// omp_set_num_threads sets the nthreads-var of the calling thread's own data environment (OpenMP 5.0, 2.4.1 and
/// 3.2.1), so this changes nothing for other threads: calls from several threads do not disturb one another.
class ScopedOpenMPThreads {
 public:
  explicit ScopedOpenMPThreads(int num_threads);
  ~ScopedOpenMPThreads();
  ScopedOpenMPThreads(const ScopedOpenMPThreads&) = delete;
  ScopedOpenMPThreads& operator=(const ScopedOpenMPThreads&) = delete;

 private:
  int previous_threads_ = 0;
};

/// Open3D 0.16 draws FGR's tuples and RANSAC's samples from one process-wide generator, which its API only lets a
/// caller seed: the calls that seed it hold this lock until they are done, so that each sees its own seeded stream
/// (and gives the answer it gives alone) when several threads register at once.
std::unique_lock<std::mutex> open3d_random_turn();

/// A 32-bit seed derived from the content of both clouds and a user seed: deterministic per pair and independent of
/// the order in which pairs are processed (so that sharded and resumed runs give the same answers).
int content_seed(const PointCloud& source, const PointCloud& target, uint64_t seed);

void check_positive(double value, const char* name);

}  // namespace hdmnet::classical_detail
