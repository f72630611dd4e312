#include "hdmnet/classical/icp.h"

#include <cmath>
#include <cstdio>

#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "open3d_util.h"

namespace hdmnet {

namespace o3r = open3d::pipelines::registration;
using namespace classical_detail;

namespace {

void check_options(const IcpOptions& o, bool plane) {
  check_positive(o.max_correspondence_distance_m, "ICP max_correspondence_distance_m");
  if (o.max_iterations <= 0)
    throw Error("ICP max_iterations must be positive, got " + std::to_string(o.max_iterations));
  if (o.relative_fitness < 0 || o.relative_rmse < 0) throw Error("ICP convergence thresholds must be >= 0");
  if (plane) {
    check_positive(o.normals_radius_m, "ICP normals_radius_m");
    if (o.normals_max_nn < 3)
      throw Error("ICP normals_max_nn must be at least 3, got " + std::to_string(o.normals_max_nn));
  }
  if (o.num_threads < 0) throw Error("ICP num_threads must be >= 0, got " + std::to_string(o.num_threads));
}

enum class IcpKind { kPoint, kPlane, kGeneralized };

// One Open3D ICP run on already converted clouds.
RegistrationResult run_icp(const open3d::geometry::PointCloud& source, const open3d::geometry::PointCloud& target,
                           const Transform& T_init, double max_distance_m, const IcpOptions& o, IcpKind kind) {
  const o3r::ICPConvergenceCriteria criteria(o.relative_fitness, o.relative_rmse, o.max_iterations);
  o3r::RegistrationResult r;
  if (kind == IcpKind::kPlane)
    r = o3r::RegistrationICP(source, target, max_distance_m, T_init.matrix(),
                             o3r::TransformationEstimationPointToPlane(), criteria);
  else if (kind == IcpKind::kPoint)
    r = o3r::RegistrationICP(source, target, max_distance_m, T_init.matrix(),
                             o3r::TransformationEstimationPointToPoint(false), criteria);
  else
    r = o3r::RegistrationGeneralizedICP(source, target, max_distance_m, T_init.matrix(),
                                        o3r::TransformationEstimationForGeneralizedICP(), criteria);
  RegistrationResult out;
  out.inliers = r.correspondence_set_.size();
  out.confidence = r.fitness_;
  if (r.correspondence_set_.empty() || !r.transformation_.allFinite()) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "ICP found no correspondence within %.2f m of the initial guess", max_distance_m);
    out.T_target_source = T_init;
    out.valid = false;
    out.message = msg;
    return out;
  }
  Transform T;
  T.matrix() = r.transformation_;
  out.T_target_source = geometry::orthonormalized(T);
  out.valid = true;
  char msg[96];
  std::snprintf(msg, sizeof msg, "inlier rmse %.3f m", r.inlier_rmse_);
  out.message = msg;
  return out;
}

RegistrationResult icp(const PointCloud& source, const PointCloud& target, const Transform& T_init,
                       const IcpOptions& options, IcpKind kind) {
  const auto t0 = SteadyClock::now();
  check_options(options, kind != IcpKind::kPoint);
  const ScopedOpenMPThreads threads(options.num_threads);
  const auto src = to_open3d(source, "ICP source cloud");
  const auto tgt = to_open3d(target, "ICP target cloud");
  if (kind != IcpKind::kPoint) estimate_normals(*tgt, options.normals_radius_m, options.normals_max_nn);
  // GICP's covariances come from the normals' neighbourhoods (Open3D computes them from the normals when present).
  if (kind == IcpKind::kGeneralized) estimate_normals(*src, options.normals_radius_m, options.normals_max_nn);
  RegistrationResult r = run_icp(*src, *tgt, T_init, options.max_correspondence_distance_m, options, kind);
  r.timings.method_ms = ms_since(t0);
  return r;
}

}  // namespace

RegistrationResult icp_point_to_plane(const PointCloud& source, const PointCloud& target,
                                      const Transform& T_init_target_source, const IcpOptions& options) {
  return icp(source, target, T_init_target_source, options, IcpKind::kPlane);
}

RegistrationResult icp_point_to_point(const PointCloud& source, const PointCloud& target,
                                      const Transform& T_init_target_source, const IcpOptions& options) {
  return icp(source, target, T_init_target_source, options, IcpKind::kPoint);
}

RegistrationResult icp_generalized(const PointCloud& source, const PointCloud& target,
                                   const Transform& T_init_target_source, const IcpOptions& options) {
  return icp(source, target, T_init_target_source, options, IcpKind::kGeneralized);
}

RegistrationResult icp_point_to_plane_multiscale(const PointCloud& source, const PointCloud& target,
                                                 const Transform& T_init_target_source,
                                                 const std::vector<double>& distances_m, const IcpOptions& base) {
  const auto t0 = SteadyClock::now();
  if (distances_m.empty()) throw Error("multi-scale ICP needs at least one correspondence distance");
  for (double d : distances_m) check_positive(d, "multi-scale ICP correspondence distance");
  check_options(base, true);
  const ScopedOpenMPThreads threads(base.num_threads);
  const auto src = to_open3d(source, "ICP source cloud");
  const auto tgt = to_open3d(target, "ICP target cloud");
  estimate_normals(*tgt, base.normals_radius_m, base.normals_max_nn);

  RegistrationResult result;
  result.T_target_source = T_init_target_source;
  std::map<std::string, double> stages;
  for (double d : distances_m) {
    const auto ts = SteadyClock::now();
    RegistrationResult stage = run_icp(*src, *tgt, result.T_target_source, d, base, IcpKind::kPlane);
    char key[32];
    std::snprintf(key, sizeof key, "icp_%.2fm", d);
    stages[key] = ms_since(ts);
    // A stage that finds nothing leaves the previous (valid) estimate unusable too: report it as the failure.
    result = stage;
    if (!result.valid) break;
  }
  result.stage_times_ms = std::move(stages);
  result.timings.method_ms = ms_since(t0);
  return result;
}

}  // namespace hdmnet
