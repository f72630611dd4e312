// The world's route, the ego drive along it, the cross streets and the roads with their markings. (WorldBuilder,
// src/sim/world_builder.h)
#include <algorithm>
#include <cmath>

#include "hdmnet/core/error.h"
#include "objects.h"
#include "world_builder.h"

namespace hdmnet::sim::world_detail {

void WorldBuilder::make_route(World& w) {
  const double needed = o_.duration_s * std::min(o_.max_speed_mps, p_.speed_limit) + 2.0 * o_.margin_m + 200.0;
  std::vector<RoutePiece> pieces;
  double heading = 0.0, total = 0.0;  // relative to the initial heading; kept within +-90 deg (no self crossing)
  auto turn = [&](double angle, double radius) {
    double dir = rng_.uniform01() < 0.5 ? 1.0 : -1.0;
    if (std::abs(heading + dir * angle) > M_PI / 2 + 1e-9) dir = -dir;
    double a = angle;
    if (std::abs(heading + dir * a) > M_PI / 2 + 1e-9) a = M_PI / 2 - std::abs(heading);
    if (a < 1e-3) return;
    radius = std::max(radius, p_.min_turn_radius);
    pieces.push_back({a * radius, dir / radius});
    heading += dir * a;
    total += a * radius;
  };
  // The drive starts on a straight, so the first scans see a street and not a junction.
  pieces.push_back({o_.margin_m + rng_.uniform(20.0, 80.0), 0.0});
  total = pieces.back().length_m;
  const SceneRecipe& r = recipe(o_.type);
  while (total < needed) {
    const double straight = r.straight_m.draw(rng_);
    pieces.push_back({straight, 0.0});
    total += straight;
    if (r.corner_p > 0 && rng_.uniform01() < r.corner_p)
      turn(M_PI / 2, r.corner_radius_m.draw(rng_));
    else
      turn(r.bend_deg.draw(rng_) * M_PI / 180, r.bend_radius_m.draw(rng_));
  }
  std::vector<ElevationWave> elevation;
  for (int k = 0; k < 3; ++k)
    elevation.push_back({p_.elevation_amp / (1 << k) * rng_.uniform(0.5, 1.0),
                         p_.elevation_wavelength / (1 << k) * rng_.uniform(0.7, 1.3), rng_.uniform(0, 2 * M_PI)});
  w.route = Route({0.0, 0.0}, rng_.uniform(-M_PI, M_PI), 0.0, pieces, elevation);
}

void WorldBuilder::make_drive(World& w) {
  DriveOptions d;
  d.max_speed_mps = std::min(o_.max_speed_mps, p_.speed_limit);
  d.min_cruise_speed_mps = std::min(d.max_speed_mps, o_.type == SceneType::kHighway ? 11.0 : 6.0);
  d.stop_probability = p_.stop_probability;
  Rng drive_rng(splitmix(seed_ ^ 0xD51Eull));
  const double s0 = o_.margin_m;
  w.drive = Drive(w.route, s0, o_.duration_s, d, drive_rng);
  // Scenery only where the sensor can see it during the drive.
  double s_max = s0;
  for (double t = 0.0; t <= o_.duration_s + 1e-9; t += 0.5) s_max = std::max(s_max, w.drive.s_at(t));
  s_max = std::max(s_max, w.drive.s_at(o_.duration_s));
  s_lo_ = std::max(0.0, s0 - o_.margin_m);
  s_hi_ = std::min(w.route.length_m(), s_max + o_.margin_m);
  // The ego lane: one of the lanes in the direction of travel.
  // The inner lane more often than not (the outer one runs along parked cars and the shoulder).
  const int lane = p_.lanes_per_direction == 1 || rng_.uniform01() < 0.6
                       ? 0
                       : 1 + static_cast<int>(rng_.uniform_index(static_cast<uint64_t>(p_.lanes_per_direction - 1)));
  ego_lane_ = lane;
  w.ego_motion.lane_offset_m = -lane_centre(lane);
  w.ego_motion.wander_amplitude_m = rng_.uniform(0.05, 0.25);
  w.ego_motion.wander_wavelength_m = rng_.uniform(50, 150);
  w.ego_motion.wander_phase_rad = rng_.uniform(0, 2 * M_PI);
  w.ego_motion.cross_slope = p_.cross_slope;
  w.ego_motion.crown_half_width_m = p_.crown;
}

double WorldBuilder::lane_centre(int k) const {
  const double inner = o_.type == SceneType::kHighway ? 1.3 : 0.0;
  return inner + (k + 0.5) * p_.lane_w;
}

void WorldBuilder::add_main_stations() {
  for (double s = s_lo_; s <= s_hi_; s += 0.5) {
    const RoutePoint rp = route_->at(s);
    stations_.push_back({rp.xy, rp.z_m, p_.corridor_half, p_.verge_w, p_.verge_end_h + gutter(p_) - 0.05});
  }
  for (double s = s_lo_; s <= s_hi_; s += 0.25) mark_corridor(route_->at(s), p_.corridor_half + p_.verge_w);
}

void WorldBuilder::mark_corridor(const RoutePoint& rp, double half) {
  for (double l = -half; l <= half; l += 0.25) occupancy_.mark_point(rp.offset(l));
}

bool WorldBuilder::in_mouth(double s, int side) const {
  for (const auto& m : mouths_)
    if (m.side == side && s >= m.s0 && s <= m.s1) return true;
  return false;
}

void WorldBuilder::add_cross_streets() {
  if (!is_street(type_)) return;
  const auto& starts = route_->piece_starts();
  TypeParams sp = p_;
  sp.lanes_per_direction = 1;
  sp.parking_w = 0.0;
  sp.road_half = sp.lane_w;
  sp.corridor_half = sp.road_half + sp.sidewalk_w;
  stub_params_ = sp;
  const double mouth_half = sp.corridor_half + sp.verge_w;
  for (std::size_t i = 0; i < route_->pieces().size(); ++i) {
    if (route_->pieces()[i].curvature_1pm != 0.0) continue;
    const double a = std::max(starts[i] + 35.0, s_lo_ + 20.0), b = std::min(starts[i + 1] - 35.0, s_hi_ - 20.0);
    for (double s = a + rng_.uniform(0.0, 60.0); s < b; s += rng_.uniform(70.0, 150.0)) {
      const double u = rng_.uniform01();
      for (int side : {-1, 1}) {
        if ((u < 0.25 && side > 0) || (u >= 0.25 && u < 0.5 && side < 0)) continue;
        const RoutePoint rp = route_->at(s);
        const double heading = rp.heading_rad + side * M_PI / 2;
        const double length = rng_.uniform(40.0, 90.0);
        Route stub(rp.offset(side * p_.road_half), heading, rp.z_m, {{length, 0.0}}, {});
        // The stub must not run into another part of the road network.
        double free_len = 0.0;
        for (double u2 = p_.corridor_half + p_.verge_w + 3.0 - p_.road_half; u2 <= length; u2 += 1.0) {
          const RoutePoint sp2 = stub.at(u2);
          bool ok = true;
          for (double l = -mouth_half; l <= mouth_half && ok; l += 0.5) ok = occupancy_.free_point(sp2.offset(l));
          if (!ok) break;
          free_len = u2;
        }
        if (free_len < 25.0) continue;
        Route trimmed(rp.offset(side * p_.road_half), heading, rp.z_m, {{free_len, 0.0}}, {});
        mouths_.push_back({side, s - mouth_half, s + mouth_half});
        stubs_.push_back({trimmed, side, s});
        ++stats_.cross_streets;
      }
    }
  }
  for (const auto& st : stubs_) {
    for (double u = 0.0; u <= st.route.length_m(); u += 0.5) {
      const RoutePoint rp = st.route.at(u);
      stations_.push_back({rp.xy, rp.z_m, sp.corridor_half, sp.verge_w, sp.verge_end_h + gutter(sp) - 0.05});
    }
    for (double u = 0.0; u <= st.route.length_m(); u += 0.25)
      mark_corridor(st.route.at(u), sp.corridor_half + sp.verge_w);
  }
}

void WorldBuilder::build_station_index() {
  station_xyz_.reserve(stations_.size());
  for (const auto& s : stations_)
    station_xyz_.emplace_back(static_cast<float>(s.xy.x()), static_cast<float>(s.xy.y()), 0.0f);
  kd_ = std::make_unique<geometry::KdTree>(station_xyz_);
  for (int k = 0; k < 3; ++k) {
    const double a = rng_.uniform(0, 2 * M_PI);
    const double wl = (k == 0 ? 300.0 : k == 1 ? 120.0 : 45.0) * rng_.uniform(0.7, 1.3);
    waves_.push_back({Eigen::Vector2d(std::cos(a), std::sin(a)) * (2 * M_PI / wl), p_.hills_amp / (1 << k),
                      rng_.uniform(0, 2 * M_PI)});
  }
}

double WorldBuilder::hills(const Eigen::Vector2d& xy) const {
  double h = 0.0;
  for (const auto& w : waves_) h += w.amp * std::sin(w.k.dot(xy) + w.phase);
  return h;
}

double WorldBuilder::ground_z(const Eigen::Vector2d& xy, double* dist_out, const Station** st_out) const {
  const auto [idx, d2] = kd_->nearest(Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 0.0f));
  const Station& st = stations_[idx];
  const double d = std::sqrt(static_cast<double>(d2));
  if (dist_out) *dist_out = d;
  if (st_out) *st_out = &st;
  const double base = st.base_h;
  const double u = d - (st.corridor_half + st.verge_w);
  const double t = smoothstep(u / p_.blend_w);
  return st.z_road + base + t * hills(xy);
}

void WorldBuilder::build_roads() {
  const TypeParams p = p_;
  const SceneType type = type_;
  sweep(mesh_, *route_, s_lo_, s_hi_, 1.0,
        [&](double s) { return cross_section(type, p, in_mouth(s, 1), in_mouth(s, -1)); });
  for (const auto& st : stubs_) {
    const TypeParams sp = stub_params_;
    sweep(mesh_, st.route, 0.0, st.route.length_m(), 1.0,
          [&](double) { return cross_section(type, sp, false, false); });
  }
  lane_markings();
}

CrossSection WorldBuilder::marking(double lateral, double width) const {
  const double l0 = lateral - width / 2, l1 = lateral + width / 2;
  return strip(l0, surface(l0) + 0.005, l1, surface(l1) + 0.005, Material::kLaneMarking);
}

void WorldBuilder::dashed(const Route& r, double s0, double s1, double lateral, double on, double off, double width) {
  for (double s = s0; s + on <= s1; s += on + off)
    sweep(mesh_, r, s, s + on, on, [&](double) { return marking(lateral, width); });
}

void WorldBuilder::solid(const Route& r, double s0, double s1, double lateral, double width) {
  sweep(mesh_, r, s0, s1, 2.0, [&](double) { return marking(lateral, width); });
}

void WorldBuilder::lane_markings() {
  const double lo = s_lo_, hi = s_hi_;
  switch (type_) {
    case SceneType::kUrban:
    case SceneType::kResidential:
    case SceneType::kTown:
      if (p_.lanes_per_direction == 1) {
        dashed(*route_, lo, hi, 0.0, 3.0, 6.0, 0.12);
      } else {
        solid(*route_, lo, hi, 0.1, 0.12);
        solid(*route_, lo, hi, -0.1, 0.12);
        dashed(*route_, lo, hi, p_.lane_w, 3.0, 6.0, 0.12);
        dashed(*route_, lo, hi, -p_.lane_w, 3.0, 6.0, 0.12);
      }
      break;
    case SceneType::kHighway:
      for (int side : {-1, 1}) {
        solid(*route_, lo, hi, side * 1.3, 0.15);
        solid(*route_, lo, hi, side * (1.3 + p_.lanes_per_direction * p_.lane_w), 0.2);
        for (int k = 1; k < p_.lanes_per_direction; ++k)
          dashed(*route_, lo, hi, side * (1.3 + k * p_.lane_w), 6.0, 12.0, 0.15);
      }
      break;
    case SceneType::kRural:
      dashed(*route_, lo, hi, 0.0, 3.0, 9.0, 0.12);
      solid(*route_, lo, hi, p_.road_half - 0.25, 0.12);
      solid(*route_, lo, hi, -p_.road_half + 0.25, 0.12);
      break;
  }
}

}  // namespace hdmnet::sim::world_detail
