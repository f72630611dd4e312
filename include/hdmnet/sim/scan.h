// One LiDAR sweep of a world: rays per beam and azimuth column from the sensor pose at each column's firing time,
// cast against the static world and the moving agents, then the effects real scans have (range noise, dropout by
// incidence, reflectivity and range, no sky returns, ego-vehicle self-occlusion, motion distortion).
#pragma once

#include <cstdint>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/sim/raycaster.h"
#include "hdmnet/sim/sensor.h"
#include "hdmnet/sim/world.h"

namespace hdmnet::sim {

struct ScanEffects {
  /// Each azimuth column is fired from the sensor pose at its own time within the sweep and reported in the
  /// sensor frame of that moment, as undeskewed scans (KITTI's) are; off: the whole sweep from the reference pose.
  bool motion_distortion = true;
  double range_noise_m = 0.02;       ///< standard deviation of the range error
  double azimuth_jitter_deg = 0.01;  ///< firing-angle jitter
  double random_dropout = 0.01;      ///< returns lost for no geometric reason
  /// Detection: the return power ~ reflectivity * cos(incidence)^incidence_exponent / range^2 is detected with
  /// probability 1/2 at the power of a 10% reflective target at normal incidence and `detection_range_m`; the
  /// logistic `detection_softness` (in log power) makes the loss gradual (range-dependent loss, dark and grazing
  /// surfaces fading first).
  double detection_range_m = 45.0;
  double incidence_exponent = 0.3;
  double detection_softness = 0.5;
  double min_cos_incidence = 0.015;  ///< below: never a return (beam grazing the surface)
  double intensity_noise = 0.05;
  bool self_occlusion = true;  ///< the ego vehicle's body blocks the beams that would hit it
  bool moving_agents = true;   ///< include moving cars and pedestrians
  /// The unit's calibration error, per beam (empty: none): beam b fires at its table elevation plus
  /// `beam_elevation_error_deg[b]` and at the column's azimuth plus `beam_azimuth_error_deg[b]`, while its points
  /// are computed at the table's angles, and reports ranges `beam_range_error_m[b]` too long. Real scanners keep such
  /// errors after factory calibration; they show as offsets between neighbouring rings on one surface
  /// (docs/design/realism.md). draw_calibration_error.
  std::vector<double> beam_elevation_error_deg, beam_azimuth_error_deg, beam_range_error_m;
};

/// Fills `effects`' per-beam calibration error with normal draws of the given standard deviations, from `seed`
/// alone (one unit: the same errors for every sweep of a sequence). Zero deviations leave the error empty.
struct CalibrationErrorSigmas {
  double elevation_deg = 0.0, azimuth_deg = 0.0, range_m = 0.0;
};
void draw_calibration_error(ScanEffects& effects, int num_beams, const CalibrationErrorSigmas& sigmas, uint64_t seed);

/// Per-point labels that are not written to disk (tests, realism statistics).
struct PointLabels {
  std::vector<Material> material;
  std::vector<uint8_t> dynamic;  ///< 1 when the point lies on a moving agent
};

struct ScanResult {
  /// Points in the sensor frame (x, y, z), intensity in [0, 1] and ring (beam index, 0 = highest), stored
  /// ring by ring from the highest beam, each ring by azimuth counter-clockwise from straight ahead (the order of
  /// KITTI's .bin files).
  PointCloud cloud;
  PointLabels labels;
  Transform T_world_sensor = Transform::Identity();  ///< at the reference time (the sweep's middle)
  std::size_t rays = 0, blocked_by_ego = 0, no_hit = 0, dropped = 0;
};

/// Simulates the sweep whose middle is at `t_ref_s`. The sweep runs from t_ref - T/2 to t_ref + T/2,
/// counter-clockwise from straight behind, and faces straight ahead at t_ref (KITTI's cameras are triggered when
/// the scanner faces forward). Deterministic for a
/// given seed. `caster` must hold `world.static_mesh`.
ScanResult simulate_scan(const World& world, const RayCaster& caster, const SensorModel& sensor,
                         const ScanEffects& effects, double t_ref_s, uint64_t seed);

/// T_world_sensor at time t: the ego pose composed with the sensor mounting.
Transform sensor_pose(const World& world, const SensorModel& sensor, double t_s);

}  // namespace hdmnet::sim
