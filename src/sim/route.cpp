#include "hdmnet/sim/route.h"

#include <algorithm>
#include <cmath>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

Route::Route(Eigen::Vector2d start_xy, double start_heading, double start_z, std::vector<RoutePiece> pieces,
             std::vector<ElevationWave> elevation)
    : pieces_(std::move(pieces)), elevation_(std::move(elevation)), z0_m_(start_z) {
  if (pieces_.empty()) throw Error("Route: needs at least one piece");
  Eigen::Vector2d xy = start_xy;
  double h = start_heading, s = 0.0;
  for (const auto& p : pieces_) {
    if (!(p.length_m > 0.0)) throw Error("Route: piece lengths must be positive");
    starts_.push_back(s);
    start_xy_.push_back(xy);
    start_heading_.push_back(h);
    const double k = p.curvature_1pm, u = p.length_m;
    if (std::abs(k) < 1e-12) {
      xy += u * Eigen::Vector2d(std::cos(h), std::sin(h));
    } else {
      xy += Eigen::Vector2d(std::sin(h + k * u) - std::sin(h), -std::cos(h + k * u) + std::cos(h)) / k;
      h += k * u;
    }
    s += u;
  }
  starts_.push_back(s);
  length_m_ = s;
}

RoutePoint Route::at(double s) const {
  s = std::clamp(s, 0.0, length_m_);
  const auto it = std::upper_bound(starts_.begin(), starts_.end() - 1, s);
  const std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, (it - starts_.begin()) - 1));
  const std::size_t piece = std::min(i, pieces_.size() - 1);
  const double u = s - starts_[piece];
  const double k = pieces_[piece].curvature_1pm, h0 = start_heading_[piece];
  RoutePoint rp;
  rp.curvature_1pm = k;
  if (std::abs(k) < 1e-12) {
    rp.xy = start_xy_[piece] + u * Eigen::Vector2d(std::cos(h0), std::sin(h0));
    rp.heading_rad = h0;
  } else {
    rp.xy = start_xy_[piece] +
            Eigen::Vector2d(std::sin(h0 + k * u) - std::sin(h0), -std::cos(h0 + k * u) + std::cos(h0)) / k;
    rp.heading_rad = h0 + k * u;
  }
  rp.z_m = z0_m_;
  for (const auto& w : elevation_) {
    const double f = 2.0 * M_PI / w.wavelength_m;
    rp.z_m += w.amplitude_m * (std::sin(f * s + w.phase_rad) - std::sin(w.phase_rad));
    rp.grade += w.amplitude_m * f * std::cos(f * s + w.phase_rad);
  }
  return rp;
}

Drive::Drive(const Route& route, double s0, double duration_s, const DriveOptions& o, Rng& rng) {
  if (!(duration_s >= 0.0)) throw Error("Drive: negative duration");
  if (!(o.max_speed_mps > 0.0 && o.max_accel_mps2 > 0.0 && o.max_decel_mps2 > 0.0))
    throw Error("Drive: speeds and accelerations must be positive");
  // Speed limit along the route from curvature, propagated backwards with the comfortable deceleration so that
  // the car has slowed down by the time it enters a curve; zero at the end of the route.
  const double ds = 1.0;
  const std::size_t n = static_cast<std::size_t>(route.length_m() / ds) + 1;
  std::vector<double> vlim(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double k = std::abs(route.at(static_cast<double>(i) * ds).curvature_1pm);
    vlim[i] = k > 1e-9 ? std::min(o.max_speed_mps, std::sqrt(o.max_lateral_accel_mps2 / k)) : o.max_speed_mps;
  }
  const double end_margin_m = 30.0;
  for (std::size_t i = 0; i < n; ++i)
    if (static_cast<double>(i) * ds > route.length_m() - end_margin_m) vlim[i] = 0.0;
  const double comfort_decel = 0.6 * o.max_decel_mps2;
  for (std::size_t i = n - 1; i-- > 0;)
    vlim[i] = std::min(vlim[i], std::sqrt(vlim[i + 1] * vlim[i + 1] + 2 * comfort_decel * ds));
  auto limit_at = [&](double s) {
    const std::size_t i = std::min(n - 1, static_cast<std::size_t>(std::max(0.0, s) / ds));
    return vlim[i];
  };

  const std::size_t steps = static_cast<std::size_t>(std::ceil(duration_s / dt_s_)) + 1;
  s_.reserve(steps + 1);
  double s = s0;
  // Mostly already cruising (as a recording that starts mid-drive), sometimes starting from a standstill.
  double v = o.initial_speed_mps;
  if (v < 0.0) v = rng.uniform01() < 0.15 ? 0.0 : rng.uniform(o.min_cruise_speed_mps, o.max_speed_mps);
  v = std::min(v, limit_at(s));
  double a = 0.0;
  // Behaviour phases: cruise at a target speed for a while, sometimes stop and wait.
  double phase_left = rng.uniform(3.0, 12.0);
  double target = rng.uniform(o.min_cruise_speed_mps, o.max_speed_mps);
  bool stopping = false;
  double wait_left = 0.0;
  const double jerk = 2.5;  // m/s^3: acceleration changes smoothly, as a driver's does
  for (std::size_t k = 0; k < steps; ++k) {
    phase_left -= dt_s_;
    if (phase_left <= 0.0) {
      if (!stopping && rng.uniform01() < o.stop_probability) {
        stopping = true;
        wait_left = rng.uniform(1.0, 6.0);
        phase_left = 1e9;
      } else {
        stopping = false;
        target = rng.uniform(o.min_cruise_speed_mps, o.max_speed_mps);
        phase_left = rng.uniform(4.0, 15.0);
      }
    }
    if (stopping && v < 0.05 && a <= 0.0) {
      wait_left -= dt_s_;
      if (wait_left <= 0.0) {
        stopping = false;
        target = rng.uniform(o.min_cruise_speed_mps, o.max_speed_mps);
        phase_left = rng.uniform(4.0, 15.0);
      }
    }
    const double v_des = stopping ? 0.0 : std::min(target, limit_at(s + v * 1.0));
    double a_des = std::clamp(0.8 * (v_des - v), -o.max_decel_mps2, o.max_accel_mps2);
    a = std::clamp(a_des, a - jerk * dt_s_, a + jerk * dt_s_);
    if (v <= 0.0 && a < 0.0) a = 0.0;
    double a_int = a;
    if (v + a_int * dt_s_ < 0.0) a_int = -v / dt_s_;  // come to rest exactly at the end of the interval
    s_.push_back(s);
    v_.push_back(v);
    a_.push_back(a_int);
    s += v * dt_s_ + 0.5 * a_int * dt_s_ * dt_s_;
    v = std::max(0.0, v + a_int * dt_s_);
    if (v == 0.0) a = std::max(a, 0.0);
  }
  s_.push_back(s);
  v_.push_back(v);
  a_.push_back(0.0);
}

namespace {
std::size_t interval_of(double t, double dt, std::size_t count) {
  if (t <= 0.0) return 0;
  return std::min(count - 1, static_cast<std::size_t>(t / dt));
}
}  // namespace

double Drive::s_at(double t) const {
  const std::size_t k = interval_of(t, dt_s_, s_.size());
  const double tau = std::clamp(t - dt_s_ * static_cast<double>(k), 0.0, dt_s_);
  return s_[k] + v_[k] * tau + 0.5 * a_[k] * tau * tau;
}

double Drive::speed_at(double t) const {
  const std::size_t k = interval_of(t, dt_s_, s_.size());
  const double tau = std::clamp(t - dt_s_ * static_cast<double>(k), 0.0, dt_s_);
  return std::max(0.0, v_[k] + a_[k] * tau);
}

double Drive::accel_at(double t) const { return a_[interval_of(t, dt_s_, s_.size())]; }

double road_surface_offset(double slope, double crown, double lateral) {
  return -slope * std::max(0.0, std::abs(lateral) - crown);
}

Transform vehicle_pose(const Route& route, const VehicleMotion& m, double s, double v, double a) {
  const RoutePoint rp = route.at(s);
  const double f = 2.0 * M_PI / m.wander_wavelength_m;
  const double lateral = m.lane_offset_m + m.wander_amplitude_m * std::sin(f * s + m.wander_phase_rad);
  const double dlat_ds = m.wander_amplitude_m * f * std::cos(f * s + m.wander_phase_rad);
  const Eigen::Vector2d xy = rp.offset(lateral);
  const double yaw = rp.heading_rad + std::atan(dlat_ds);
  // Ry(pitch) > 0 turns the nose down: down hill and when braking.
  const double pitch = -std::atan(rp.grade) - m.pitch_per_accel_rad * a;
  // Rx(roll) > 0 lifts the left side: in left turns (body rolls out) and on the right half of a crowned road.
  const double side_slope =
      std::abs(lateral) > m.crown_half_width_m ? (lateral < 0 ? m.cross_slope : -m.cross_slope) : 0.0;
  const double roll = m.roll_per_lateral_accel_rad * v * v * rp.curvature_1pm + std::atan(side_slope);
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(yaw, pitch, roll);
  T.translation() =
      Eigen::Vector3d(xy.x(), xy.y(), rp.z_m + road_surface_offset(m.cross_slope, m.crown_half_width_m, lateral));
  return T;
}

}  // namespace hdmnet::sim
