#include "hdmnet/sim/sensor.h"

#include <cmath>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

void SensorModel::validate() const {
  if (elevations_deg.empty()) throw Error("sensor '" + name + "': no beams");
  if (beam_height_offsets_m.size() != elevations_deg.size())
    throw Error("sensor '" + name + "': " + std::to_string(beam_height_offsets_m.size()) + " beam offsets for " +
                std::to_string(elevations_deg.size()) + " beams");
  for (double e : elevations_deg)
    if (!(e > -90.0 && e < 90.0)) throw Error("sensor '" + name + "': beam elevation " + std::to_string(e) + " deg");
  if (azimuth_columns < 8) throw Error("sensor '" + name + "': azimuth_columns must be >= 8");
  if (!(rotation_hz > 0.0)) throw Error("sensor '" + name + "': rotation_hz must be positive");
  if (!(min_range_m >= 0.0 && max_range_m > min_range_m))
    throw Error("sensor '" + name + "': need 0 <= min_range_m < max_range_m");
}

SensorModel hdl64e_kitti() {
  SensorModel s;
  s.name = "hdl64e";
  // Upper block: 32 lasers from +2.0 deg in 1/3 deg steps; lower block: 32 lasers from -8.83 to -24.9 deg.
  for (int i = 0; i < 32; ++i) {
    s.elevations_deg.push_back(2.0 - i / 3.0);
    s.beam_height_offsets_m.push_back(0.20);
  }
  for (int j = 0; j < 32; ++j) {
    s.elevations_deg.push_back(-8.83 + (-24.9 + 8.83) * j / 31.0);
    s.beam_height_offsets_m.push_back(0.13);
  }
  s.azimuth_columns = 2083;
  s.rotation_hz = 10.0;
  s.min_range_m = 2.5;
  s.max_range_m = 120.0;
  s.T_ego_sensor = Transform::Identity();
  s.T_ego_sensor.translation() = Eigen::Vector3d(0.0, 0.0, 1.73);
  // The occluding outline of the KITTI car (ego origin on the road below the sensor): a body and a cabin box,
  // fitted to the share of returns each of the real scans' lowest rings loses (docs/design/realism.md).
  s.ego_body = {{{-1.65, -0.82, 0.20}, {1.99, 0.82, 1.16}}, {{-0.72, -0.70, 0.20}, {0.24, 0.70, 1.19}}};
  return s;
}

SensorModel hdl32e_nuscenes() {
  SensorModel s;
  s.name = "hdl32e";
  for (int i = 0; i < 32; ++i) {
    s.elevations_deg.push_back(10.67 + (-30.67 - 10.67) * i / 31.0);
    s.beam_height_offsets_m.push_back(0.0);
  }
  s.azimuth_columns = 1085;
  s.rotation_hz = 20.0;
  s.min_range_m = 1.0;
  s.max_range_m = 100.0;
  // LIDAR_TOP of the kind nuScenes' calibrated_sensor table records: 0.94 m ahead of the rear axle, 1.84 m up,
  // sensor x axis pointing to the right of the car (a yaw of about -90 deg) with a slight tilt.
  const Eigen::Quaterniond q(0.7077955119163518, -0.006492242056004365, 0.010646214713995808, -0.7063073142877817);
  s.T_ego_sensor = Transform::Identity();
  s.T_ego_sensor.linear() = q.normalized().toRotationMatrix();
  s.T_ego_sensor.translation() = Eigen::Vector3d(0.943713, 0.0, 1.84023);
  // Renault Zoe (ego origin at the rear axle on the road): body and cabin.
  s.ego_body = {{{-0.85, -0.88, 0.15}, {3.25, 0.88, 0.95}}, {{-0.55, -0.75, 0.15}, {2.05, 0.75, 1.56}}};
  return s;
}

SensorModel sensor_by_name(const std::string& name) {
  if (name == "hdl64e") return hdl64e_kitti();
  if (name == "hdl32e") return hdl32e_nuscenes();
  throw Error("unknown sensor '" + name + "' (expected hdl64e or hdl32e)");
}

}  // namespace hdmnet::sim
