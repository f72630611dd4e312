// Iterative closest point on Open3D 0.16 (point-to-point and point-to-plane), as plain functions for callers that
// only need a refinement (e.g. `hdmnet pairs --refine-icp` refining ground truth) and as the building block of the
// icp_p2p / icp_p2pl registration methods. Open3D stays out of this header.
#pragma once

#include <vector>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/registration/registration.h"

namespace hdmnet {

/// Options of one ICP run. Defaults suit outdoor scans voxelised at 0.3 m.
struct IcpOptions {
  /// Pairs farther apart than this (after applying the current estimate) are not correspondences, in metres.
  /// 1.0 m tolerates the ~0.3 m voxel spacing plus a moderate initial error; smaller values refine, larger ones
  /// reach farther but let wrong pairs in.
  double max_correspondence_distance_m = 1.0;
  int max_iterations = 50;
  /// Convergence: stop when fitness and inlier RMSE change by less than these between iterations (relative).
  double relative_fitness = 1e-6;
  double relative_rmse = 1e-6;
  /// Point-to-plane only: normals of the *target* are estimated from neighbours within this radius (metres),
  /// at most `normals_max_nn` of them. 1.0 m spans ~3 voxels of 0.3 m in every direction, enough for a stable plane.
  double normals_radius_m = 1.0;
  int normals_max_nn = 30;
  /// Open3D's OpenMP threads for this call (correspondence search, normals); 0 leaves OpenMP's setting alone.
  int num_threads = 0;
};

/// Point-to-plane ICP from `T_init_target_source`: minimises sum ((T p - q) . n_q)^2 over nearest-neighbour pairs.
/// Returns T_target_source with confidence = fitness (fraction of source points with a correspondence within the
/// distance), inliers = that count, valid = false (with a message) when no correspondence was found at all (the
/// returned T is then the initial guess, which is not an estimate). Throws hdmnet::Error on an empty cloud or
/// invalid options. Clouds are used as given: voxelise them first.
RegistrationResult icp_point_to_plane(const PointCloud& source, const PointCloud& target,
                                      const Transform& T_init_target_source, const IcpOptions& options = {});

/// Point-to-point ICP (minimises sum |T p - q|^2); same contract as icp_point_to_plane, normals unused.
RegistrationResult icp_point_to_point(const PointCloud& source, const PointCloud& target,
                                      const Transform& T_init_target_source, const IcpOptions& options = {});

/// Generalized ICP (Segal, Haehnel, Thrun, RSS 2009; Open3D's): plane-to-plane, each point's covariance from its
/// `normals_max_nn` neighbours within `normals_radius_m`, in both clouds. Same contract as icp_point_to_plane.
RegistrationResult icp_generalized(const PointCloud& source, const PointCloud& target,
                                   const Transform& T_init_target_source, const IcpOptions& options = {});

/// Coarse-to-fine point-to-plane ICP: one run per distance in `distances_m` (default 1.0 -> 0.5 -> 0.3 m, how
/// the benchmarks refine KITTI ground truth), each started from the previous result. `base` supplies the other
/// options (its max_correspondence_distance_m is ignored). Target normals are computed once. The result carries
/// the last stage's fitness; stage_times_ms holds each stage ("icp_1.00m", ...).
RegistrationResult icp_point_to_plane_multiscale(const PointCloud& source, const PointCloud& target,
                                                 const Transform& T_init_target_source,
                                                 const std::vector<double>& distances_m = {1.0, 0.5, 0.3},
                                                 const IcpOptions& base = {});

}  // namespace hdmnet
