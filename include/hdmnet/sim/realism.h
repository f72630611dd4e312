// Statistics that put simulated and real scans side by side (the realism measure of the simulator): points per
// scan, range histogram, points per beam, share of ground points, nearest-neighbour spacing after voxelisation.
#pragma once

#include <string>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::sim {

struct RealismOptions {
  int num_beams = 64;
  /// Ground: points below this height in the sensor frame (KITTI's sensor is 1.73 m above the road, so
  /// -1.4 m keeps a 0.33 m band over a flat road; the same rule for both sides of the comparison).
  double ground_z_max_m = -1.4;
  /// Points closer than this are left out first: files that hold a point for every ray (nuScenes' LIDAR_TOP puts
  /// the rays without a return near the origin, and returns from the car's roof within 3 m).
  double min_range_m = 0.0;
  std::vector<double> range_edges_m = {0, 5, 10, 15, 20, 30, 40, 50, 60, 80, 120};
  double voxel_size_m = 0.3;
  /// Surface patches for the noise statistics: every `patch_stride`-th point is a patch centre, the patch is its
  /// neighbours within `patch_radius_m`.
  std::size_t patch_stride = 40;
  double patch_radius_m = 0.5;
};

/// Beam index of every point of a scan stored ring by ring (KITTI's .bin order, also the simulator's): each ring
/// runs counter-clockwise from azimuth 0, so the azimuth (in [0, 2 pi)) drops by more than pi where a ring
/// starts. When fewer than `num_beams` such segments show (rings without any return), the segments are matched,
/// in order, to increasing beams by their median elevation against `elevations_deg`; when there are more segments
/// than beams or fewer than half as many (a file not stored ring by ring: in random order, or column by column as
/// nuScenes sweeps are), each point goes to the beam of the nearest elevation. Uses
/// `cloud.ring` when the cloud has it. Throws hdmnet::Error when there is no elevation table to match against.
std::vector<int> recover_beams(const PointCloud& cloud, int num_beams, const std::vector<double>& elevations_deg);

/// How far a scan's points lie off the local surface, split into noise along each ring and offsets between
/// rings. A patch's plane is fitted to all its points (PCA); per ring the residuals' spread is the ring's noise
/// and their mean the ring's offset. Range noise shows on walls (the beam meets them near normal incidence);
/// per-beam calibration errors show as offsets between the rings on the road and on walls, which a scanner
/// without them would not have beyond the noise averaged over a ring's points.
struct SurfaceNoise {
  std::size_t patches = 0;
  double ring_noise_m = 0.0;   ///< median over patches of the residuals' RMS spread within a ring
  double ring_offset_m = 0.0;  ///< median over patches of the RMS of the rings' mean residuals
};

struct ScanStats {
  std::size_t points = 0;
  std::vector<double> range_share;      ///< share of points per range bin (RealismOptions::range_edges_m)
  std::vector<double> points_per_beam;  ///< num_beams entries, index 0 = highest beam
  double ground_share = 0.0;
  std::size_t voxels = 0;                     ///< points left after voxelisation
  double nn_mean_m = 0.0, nn_median_m = 0.0;  ///< nearest-neighbour distance after voxelisation
  double intensity_mean = 0.0;
  double min_range_m = 0.0, median_range_m = 0.0;
  /// Local plane fits (surface_noise below) on walls (5-20 m away) and on the road (4-12 m).
  SurfaceNoise wall, ground;
};

ScanStats compute_scan_stats(const PointCloud& cloud, const std::vector<double>& elevations_deg,
                             const RealismOptions& options);
/// Element-wise mean over scans.
ScanStats mean_stats(const std::vector<ScanStats>& scans);

/// A Markdown table of two sets side by side (e.g. "simulated" and "real KITTI 00").
std::string format_realism_report(const ScanStats& a, const std::string& a_name, const ScanStats& b,
                                  const std::string& b_name, const RealismOptions& options);

}  // namespace hdmnet::sim
