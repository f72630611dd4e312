// FPFH descriptors (Rusu et al. 2009, via Open3D) and nearest-neighbour matching in descriptor space, the part
// Open3D 0.16's C++ API lacks (it has no CorrespondencesFromFeatures). Open3D stays out of this header.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet {

/// Defaults follow Open3D's global-registration guidance for a voxel size v = 0.3 m: normals from ~3v, descriptors
/// from 5v.
struct FpfhOptions {
  double normals_radius_m = 1.0;  ///< normals from neighbours within this radius, metres
  int normals_max_nn = 30;        ///< ... and at most this many of them
  double feature_radius_m = 1.5;  ///< FPFH histogram support radius, metres (5 x 0.3 m voxels)
  int feature_max_nn = 100;       ///< ... at most this many neighbours
  int num_threads = 0;            ///< OpenMP threads for this call; 0 leaves OpenMP's setting alone
};

/// 33 x N FPFH descriptors, one column per point of `cloud` (normals are estimated inside, oriented towards the
/// sensor at the origin). Throws hdmnet::Error on an empty cloud or invalid options.
Eigen::MatrixXd compute_fpfh(const PointCloud& cloud, const FpfhOptions& options = {});

struct FeatureMatch {
  uint32_t source = 0;  ///< column of the source descriptors
  uint32_t target = 0;  ///< column of the target descriptors
  bool operator==(const FeatureMatch& o) const { return source == o.source && target == o.target; }
};

struct FeatureMatchOptions {
  /// Keep only mutual nearest neighbours (i's nearest target is j and j's nearest source is i).
  bool mutual = true;
  /// When mutual matching leaves fewer than this many matches, fall back to every source point's nearest target
  /// (as Open3D's own feature-matching RANSAC does), so that RANSAC still has something to sample from.
  std::size_t min_mutual_matches = 9;
  /// Approximate search: accept a neighbour within (1 + eps) times the nearest distance; 0 = exact.
  double search_eps = 0.0;
  int num_threads = 0;  ///< OpenMP threads; 0 leaves OpenMP's setting alone
};

/// Nearest neighbours in descriptor space (Euclidean, float k-d tree) from source to target, optionally mutual. Both
/// matrices are D x N with the same D. Matches come in ascending source order. Throws Error when either side is
/// empty or the dimensions differ.
std::vector<FeatureMatch> match_features(const Eigen::MatrixXd& source_features, const Eigen::MatrixXd& target_features,
                                         const FeatureMatchOptions& options = {});

}  // namespace hdmnet
