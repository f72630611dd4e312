// Preprocessing (docs/reference/data_formats.md "Scans"): voxel downsampling, then random sampling to a fixed N
// (padding when short).
#pragma once

#include <cstdint>
#include <string>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::geometry {

enum class VoxelMode {
  kFirstPoint,  ///< keep one original point per voxel, the first in input order (the paper's way)
  kCentroid,    ///< replace each voxel's points by their mean (intensity averaged; ring of the first point)
};
VoxelMode parse_voxel_mode(const std::string& name);  ///< "first" or "centroid"

/// Voxel grid downsampling with cubic voxels of `voxel_size_m` (> 0). Output points come in order of their voxel's
/// first point in the input, so the result is deterministic. Non-finite points must have been removed.
PointCloud voxel_downsample(const PointCloud& cloud, double voxel_size_m, VoxelMode mode = VoxelMode::kFirstPoint);

/// Exactly `n` points: without replacement when the cloud has at least n (a uniformly random subset, in random
/// order); otherwise every point once plus n - size() duplicates drawn uniformly (padding). Seeded,
/// deterministic. Throws Error when the cloud is empty or n == 0.
PointCloud random_sample(const PointCloud& cloud, std::size_t n, uint64_t seed);
/// The indices random_sample would take.
std::vector<std::size_t> random_sample_indices(std::size_t size, std::size_t n, uint64_t seed);

struct PreprocessOptions {
  double voxel_size_m = 0.3;  ///< <= 0 disables voxelisation
  VoxelMode voxel_mode = VoxelMode::kFirstPoint;
  std::size_t num_points = 16384;  ///< 16384 KITTI, 8192 nuScenes; 0 disables sampling
  uint64_t seed = 0;
};
/// voxel_downsample then random_sample; throws Error when nothing is left after voxelisation.
PointCloud preprocess(const PointCloud& cloud, const PreprocessOptions& options);

/// A pair's input, as every method and the evaluator prepare it: the source with `options.seed`, the target with
/// `options.seed + 1`, so that the two clouds' random samples are independent (a shared seed would pick the same
/// indices in both and make similar scans look more alike than they are).
/// The clouds are voxelised, checked (registrable_problem), then sampled; throws Error naming the cloud ("source:" /
/// "target:") when either is degenerate (the source's error when both are). On a machine with more than one core the
/// target is voxelised on a second thread while the caller prepares the source.
struct PreparedPair {
  PointCloud source, target;
};
PreparedPair prepare_pair(const PointCloud& source, const PointCloud& target, const PreprocessOptions& options);

/// Fewest points a voxelised cloud must keep to be registered: below it the correspondences of every method are
/// too few to be trusted (a cloud of 10 points, one point repeated, all zeros).
inline constexpr std::size_t kMinRegistrationPoints = 100;
/// Smallest spread, metres, of a cloud across its main direction (the square root of the second eigenvalue of its
/// covariance): below it the points lie on a line and the rotation about that line is undetermined.
inline constexpr double kMinRegistrationSpreadM = 0.5;
/// Why `voxelised` cannot be registered, or empty when it can: fewer than kMinRegistrationPoints points, or a spread
/// below kMinRegistrationSpreadM.
std::string registrable_problem(const PointCloud& voxelised);

}  // namespace hdmnet::geometry
