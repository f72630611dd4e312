// Spinning multi-beam LiDAR sensors and the vehicles they are mounted on: beam elevations, firing pattern, mounting,
// and the ego-vehicle body that occludes the lowest beams. Each sensor is a profile, a small JSON file
// (sensors/*.json in the source tree, share/hdmnet/sensors when installed; built into the library), so that a user's
// own sensor is a file, not code.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::sim {

/// An axis-aligned box in the ego-vehicle frame (x forward, y left, z up, origin on the road).
struct EgoBox {
  Eigen::Vector3d min_m;
  Eigen::Vector3d max_m;
};

struct SensorModel {
  std::string name;
  std::string source;  ///< where the numbers come from (the datasheet, the dataset's calibration)
  /// One elevation per beam, index 0 the highest: the order in which KITTI's .bin files store their rings.
  std::vector<double> elevations_deg;
  /// Height of each beam's emitter above the sensor-frame origin. On the HDL-64E the upper block of lasers sits
  /// ~0.2 m above the lower one; a per-ring line fit z = d tan(el) + h on the real KITTI scans gives h = 0.20 m
  /// for the upper and ~0.13 m for the lower block (docs/design/realism.md).
  std::vector<double> beam_height_offsets_m;
  int azimuth_columns = 2048;  ///< firings per revolution (per beam)
  double rotation_hz = 10.0;   ///< revolutions per second; one sweep lasts 1 / rotation_hz
  /// The turning direction seen from above: counter-clockwise (azimuth increasing with time, as the real KITTI
  /// scans' seam shows) or clockwise.
  bool counter_clockwise = true;
  /// The sweeps arrive motion-compensated: every point moved into the sensor frame of one instant, as nuScenes'
  /// LIDAR_TOP sweeps are (measured on the real ones: docs/design/realism.md). The simulator still fires each column
  /// from the pose at its own time (ScanEffects::motion_distortion), then moves its points into the frame at the
  /// sweep's reference time.
  bool deskewed = false;
  double min_range_m = 2.0;
  double max_range_m = 120.0;
  /// T_ego_sensor: the sensor frame in the ego-vehicle frame (KITTI: 1.73 m above the road, axes aligned).
  Transform T_ego_sensor = Transform::Identity();
  /// The vehicle body, whose returns the sensor never reports (self-occlusion).
  std::vector<EgoBox> ego_body;

  int num_beams() const { return static_cast<int>(elevations_deg.size()); }
  double sweep_duration_s() const { return 1.0 / rotation_hz; }
  double azimuth_step_deg() const { return 360.0 / azimuth_columns; }
  /// The axes its scans come in, by where the sensor's x axis points on the vehicle: "kitti" (forward, y left),
  /// "nuscenes" (to the right, y forward: LIDAR_TOP) or "other". The network's mountings (`--sensor-mounting`).
  std::string axes_name() const;
  /// Throws hdmnet::Error when the model is inconsistent (no beams, offsets of the wrong size, bad ranges).
  void validate() const;
};

/// A sensor profile from its JSON text; `what` names it in errors (FileError). Fields: name, description, source,
/// beams {elevations_deg: [...] highest first, or uniform: {top_deg, bottom_deg, count}; height_offsets_m: one value
/// or one per beam}, azimuth_columns, rotation_hz, rotation ("counter-clockwise" or "clockwise"), deskewed (true or
/// false, the default), range_m {min, max}, mounting {translation_m: [x, y, z], rotation_wxyz: [w, x, y, z]} (the
/// sensor in the ego frame: x forward, y left, z up, origin on the road), ego_body [{min_m, max_m}, ...]. Unknown
/// fields are errors (a typo is not silently ignored).
SensorModel parse_sensor_profile(const std::string& json_text, const std::string& what);
/// A profile file; FileError naming it when it cannot be read or is not a valid profile.
SensorModel read_sensor_profile(const std::string& path);
/// What a dataset's description (simulation.json) and a checkpoint (metadata "sensor") record of a sensor: name,
/// axes, beams, azimuth_columns, rotation_hz, max_range_m, elevations_deg.
nlohmann::json sensor_record(const SensorModel& sensor);
/// The built-in profiles' names: hdl32e, hdl64e, os1-128, os1-64, vlp16, vlp32c.
std::vector<std::string> builtin_sensor_names();
/// A built-in profile by name, or a profile file by path (a name with a '/' or ending in .json). Throws Error naming
/// the built-in ones for an unknown name.
SensorModel sensor_by_name(const std::string& name_or_path);

/// Velodyne HDL-64E S2 as mounted on the KITTI car (profile hdl64e): the published vertical angles (upper block
/// +2.0 to -8.33 deg in 1/3 deg steps, lower block -8.83 to -24.9 deg in ~1/2 deg steps: uneven spacing), 1.73 m
/// above the road, 10 Hz. The azimuth step is 0.173 deg (2083 firings per beam): the real KITTI scans' rings hold
/// up to ~2130 points and their consecutive points are mostly 0.17-0.18 deg apart, not the 0.09 deg of the
/// datasheet.
SensorModel hdl64e_kitti();
/// Velodyne HDL-32E as mounted on the nuScenes car (profile hdl32e): 32 beams evenly from +10.67 to -30.67 deg,
/// 20 Hz with 1085 firings per beam (0.33 deg), the LIDAR_TOP mounting of nuScenes (1.84 m, x to the right of the
/// car).
SensorModel hdl32e_nuscenes();

}  // namespace hdmnet::sim
