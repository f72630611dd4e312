// Roads and the motion along them: a route is a chain of straight and circular pieces with a smooth elevation
// profile, evaluated exactly at any arc length; a drive is a speed profile over time (0-15 m/s, accelerations,
// stops, slowing for curves) that gives the exact vehicle pose at any time.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet::sim {

/// A piece of constant curvature: 0 for a straight, +1/R for a left turn, -1/R for a right turn.
struct RoutePiece {
  double length_m = 0.0;
  double curvature_1pm = 0.0;
};

/// One sine term of an elevation profile z(s) = sum a sin(2 pi s / wavelength + phase).
struct ElevationWave {
  double amplitude_m = 0.0;
  double wavelength_m = 100.0;
  double phase_rad = 0.0;
};

/// The point of a route at arc length s, with the frame of the road there.
struct RoutePoint {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;  ///< direction of travel, counter-clockwise from +x
  double curvature_1pm = 0.0;
  double z_m = 0.0;    ///< road surface height at the centre line
  double grade = 0.0;  ///< dz/ds
  Eigen::Vector2d left() const { return {-std::sin(heading_rad), std::cos(heading_rad)}; }
  Eigen::Vector2d forward() const { return {std::cos(heading_rad), std::sin(heading_rad)}; }
  /// The point `lateral_m` to the left (negative: right) of the centre line.
  Eigen::Vector2d offset(double lateral_m) const { return xy + lateral_m * left(); }
};

class Route {
 public:
  Route() = default;
  Route(Eigen::Vector2d start_xy, double start_heading_rad, double start_z_m, std::vector<RoutePiece> pieces,
        std::vector<ElevationWave> elevation);
  double length_m() const { return length_m_; }
  /// Exact position, heading and elevation at arc length s (clamped to [0, length]).
  RoutePoint at(double s_m) const;
  const std::vector<RoutePiece>& pieces() const { return pieces_; }
  /// Arc-length start of each piece (pieces().size() + 1 entries, the last is length_m()).
  const std::vector<double>& piece_starts() const { return starts_; }

 private:
  std::vector<RoutePiece> pieces_;
  std::vector<double> starts_;
  std::vector<Eigen::Vector2d> start_xy_;
  std::vector<double> start_heading_;
  std::vector<ElevationWave> elevation_;
  double z0_m_ = 0.0;
  double length_m_ = 0.0;
};

/// The speed behaviour of the drive along a route.
struct DriveOptions {
  double max_speed_mps = 15.0;
  double min_cruise_speed_mps = 4.0;
  double max_accel_mps2 = 2.0;
  double max_decel_mps2 = 3.0;
  double max_lateral_accel_mps2 = 2.2;  ///< slows the car down for curves: v <= sqrt(a_lat R)
  double stop_probability = 0.25;       ///< per cruise phase: come to a full stop (lights, junctions)
  double initial_speed_mps = -1.0;      ///< < 0: at rest (15%) or a cruise speed drawn at random
};

/// A drive: arc length s(t), speed and acceleration, sampled every 10 ms with constant acceleration in between,
/// so that s(t) is exact and smooth at any t in [0, duration].
class Drive {
 public:
  Drive() = default;
  /// Plans `duration_s` of driving from arc length `s0_m`, never past the route's end (minus a margin).
  Drive(const Route& route, double s0_m, double duration_s, const DriveOptions& options, Rng& rng);
  double duration_s() const { return dt_s_ * static_cast<double>(s_.size() - 1); }
  double s_at(double t_s) const;
  double speed_at(double t_s) const;
  double accel_at(double t_s) const;

 private:
  double dt_s_ = 0.01;
  std::vector<double> s_, v_, a_;  ///< state at the start of each interval; a_ holds over the interval
};

/// How the vehicle sits on the road: lateral position (lane) and the small attitude changes of a real car.
struct VehicleMotion {
  double lane_offset_m = -1.75;      ///< lateral offset from the route centre line (negative: right)
  double wander_amplitude_m = 0.15;  ///< slow drift within the lane
  double wander_wavelength_m = 80.0;
  double wander_phase_rad = 0.0;
  double pitch_per_accel_rad = 0.004;  ///< nose dives when braking, lifts when accelerating (rad per m/s^2)
  double roll_per_lateral_accel_rad = 0.006;
  /// The road falls away from its crown (centre line, or `crown_half_width_m` beyond it) by this slope: the car
  /// sits lower and tilts towards the kerb.
  double cross_slope = 0.0;
  double crown_half_width_m = 0.0;
};

/// Height of a crowned road surface at `lateral_m` relative to its centre line.
double road_surface_offset(double cross_slope, double crown_half_width_m, double lateral_m);

/// T_world_ego at arc length s with speed v and acceleration a along the route: ego origin on the road surface,
/// x forward, z up; heading follows the lane (including the wander), pitch follows the grade and the acceleration.
Transform vehicle_pose(const Route& route, const VehicleMotion& motion, double s_m, double speed_mps,
                       double accel_mps2);

}  // namespace hdmnet::sim
