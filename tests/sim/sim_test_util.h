// Helpers of the simulator tests: a hand-built world whose geometry is known exactly.
#pragma once

#include "hdmnet/sim/scan.h"

namespace hdmnet::sim::test {

/// A straight road along +x, a constant speed, flat ground (|y| < 30 m) and two walls 20 m ahead of and behind
/// the sensor's position at t_ref (x_ref = 100 + speed t_ref), 10 m tall and 60 m wide.
inline World corridor_world(double speed_mps, double t_ref_s) {
  World w;
  w.route = Route({0.0, 0.0}, 0.0, 0.0, {{3000.0, 0.0}}, {});
  DriveOptions d;
  d.max_speed_mps = std::max(speed_mps, 0.1);
  d.min_cruise_speed_mps = d.max_speed_mps;
  d.initial_speed_mps = speed_mps;
  d.stop_probability = 0.0;
  Rng rng(1);
  w.drive = Drive(w.route, 100.0, t_ref_s + 1.0, d, rng);
  w.ego_motion.lane_offset_m = 0.0;
  w.ego_motion.wander_amplitude_m = 0.0;
  w.ego_motion.pitch_per_accel_rad = 0.0;
  w.ego_motion.roll_per_lateral_accel_rad = 0.0;
  const double x_ref = w.drive.s_at(t_ref_s);
  w.static_mesh.add_quad({0, -30, 0}, {3000, -30, 0}, {3000, 30, 0}, {0, 30, 0}, Material::kAsphalt);
  for (double x : {x_ref + 20.0, x_ref - 20.0})
    w.static_mesh.add_quad({x, -30, 0}, {x, 30, 0}, {x, 30, 10}, {x, -30, 10}, Material::kFacade);
  return w;
}

/// Effects without randomness in the geometry: no noise, no dropout, every surface detected, the whole sweep from
/// the pose at its middle.
inline ScanEffects exact_effects() {
  ScanEffects fx;
  fx.motion_distortion = false;
  fx.range_noise_m = 0.0;
  fx.azimuth_jitter_deg = 0.0;
  fx.random_dropout = 0.0;
  fx.detection_range_m = 1e6;
  fx.min_cos_incidence = 0.0;
  fx.self_occlusion = false;
  return fx;
}

}  // namespace hdmnet::sim::test
