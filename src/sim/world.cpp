#include "hdmnet/sim/world.h"
#include "hdmnet/core/random.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <unordered_set>

#include "hdmnet/core/error.h"
#include "hdmnet/core/knn.h"
#include "objects.h"

namespace hdmnet::sim {

const char* scene_type_name(SceneType type) {
  switch (type) {
    case SceneType::kUrban:
      return "urban";
    case SceneType::kResidential:
      return "residential";
    case SceneType::kHighway:
      return "highway";
    case SceneType::kRural:
      return "rural";
  }
  return "?";
}

SceneType parse_scene_type(const std::string& name) {
  if (name == "urban") return SceneType::kUrban;
  if (name == "residential") return SceneType::kResidential;
  if (name == "highway") return SceneType::kHighway;
  if (name == "rural") return SceneType::kRural;
  throw Error("unknown scene type '" + name + "' (expected urban, residential, highway or rural)");
}

double agent_arc_length(const Agent& a, double t, double s_ego) {
  const double wave = a.speed_wave_m * std::sin(2.0 * M_PI * t / a.speed_wave_period_s + a.speed_wave_phase_rad);
  if (a.follows_ego) return s_ego + a.s0_m + wave;
  return a.s0_m + a.direction * a.speed_mps * t + wave;
}

Transform agent_pose(const Agent& a, const Route& route, double t, double s_ego) {
  const RoutePoint rp = route.at(agent_arc_length(a, t, s_ego));
  const Eigen::Vector2d xy = rp.offset(a.lateral_m);
  Transform T = Transform::Identity();
  T.linear() =
      rotation_from_ypr(rp.heading_rad + (a.direction < 0 ? M_PI : 0.0), -std::atan(a.direction * rp.grade), 0.0);
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), rp.z_m + a.height_m);
  return T;
}

Transform World::ego_pose(double t) const {
  return vehicle_pose(route, ego_motion, drive.s_at(t), drive.speed_at(t), drive.accel_at(t));
}

namespace {

uint64_t splitmix(uint64_t x) { return splitmix64(x); }

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// ---------------------------------------------------------------------------------------------------------------
// Road cross sections.

struct CrossSection {
  std::vector<double> lateral, height;  ///< right (negative) to left (positive)
  std::vector<Material> material;       ///< material[i] covers the segment from point i to i + 1
  void add(double l, double h, Material m) {
    lateral.push_back(l);
    height.push_back(h);
    material.push_back(m);
  }
};

struct TypeParams {
  int lanes_per_direction = 1;
  double lane_w = 3.25;
  double parking_w = 0.0;
  double curb_h = 0.15;
  double sidewalk_w = 3.0;
  double verge_w = 2.5;
  Material verge_material = Material::kConcrete;
  Material terrain_material = Material::kGrass;
  bool median_barrier = false;
  double verge_end_h = 0.0;    ///< height of the verge's outer edge above the road
  double road_half = 0.0;      ///< centre line to the curb / the edge of the paved road
  double corridor_half = 0.0;  ///< centre line to the outer edge of the sidewalk / shoulder
  double elevation_amp = 0.5, elevation_wavelength = 600.0;
  double hills_amp = 0.3, roughness = 0.01, blend_w = 15.0;
  double speed_limit = 14.0, stop_probability = 0.3;
  double min_turn_radius = 18.0;
  double cross_slope = 0.025;  ///< crowned road surface
  double crown = 0.0;          ///< lateral extent of the flat crown (highway: the median)
};

TypeParams params_for(SceneType type, Rng& rng) {
  TypeParams p;
  switch (type) {
    case SceneType::kUrban:
      p.lanes_per_direction = rng.uniform01() < 0.5 ? 1 : 2;
      p.lane_w = 3.25;
      p.parking_w = rng.uniform01() < 0.7 ? 2.2 : 0.0;
      p.curb_h = 0.15;
      p.sidewalk_w = rng.uniform(3.0, 5.5);
      p.verge_material = Material::kConcrete;
      p.terrain_material = Material::kConcrete;
      p.elevation_amp = 0.8;
      p.elevation_wavelength = 700;
      p.hills_amp = 0.2;
      p.roughness = 0.01;
      p.speed_limit = 14.0;
      p.stop_probability = 0.15;
      break;
    case SceneType::kResidential:
      p.lanes_per_direction = 1;
      p.lane_w = 3.2;
      p.parking_w = rng.uniform01() < 0.5 ? 2.0 : 0.0;
      p.curb_h = 0.12;
      p.sidewalk_w = rng.uniform(1.5, 2.5);
      p.verge_material = Material::kGrass;
      p.terrain_material = Material::kGrass;
      p.elevation_amp = 2.0;
      p.elevation_wavelength = 500;
      p.hills_amp = 0.8;
      p.roughness = 0.04;
      p.speed_limit = 11.0;
      p.stop_probability = 0.1;
      break;
    case SceneType::kHighway:
      p.lanes_per_direction = rng.uniform01() < 0.5 ? 2 : 3;
      p.lane_w = 3.75;
      p.curb_h = 0.0;
      p.sidewalk_w = 0.0;
      p.median_barrier = true;
      p.verge_material = Material::kGrass;
      p.terrain_material = Material::kGrass;
      p.verge_end_h = -0.3;
      p.elevation_amp = 4.0;
      p.elevation_wavelength = 1500;
      p.hills_amp = 5.0;
      p.roughness = 0.05;
      p.blend_w = 25.0;
      p.speed_limit = 15.0;
      p.stop_probability = 0.02;
      p.crown = 0.3;
      break;
    case SceneType::kRural:
      p.lanes_per_direction = 1;
      p.lane_w = rng.uniform(2.8, 3.2);
      p.curb_h = 0.0;
      p.sidewalk_w = 0.0;
      p.verge_material = Material::kGrass;
      p.terrain_material = Material::kGrass;
      p.verge_end_h = -0.15;
      p.elevation_amp = 6.0;
      p.elevation_wavelength = 500;
      p.hills_amp = 6.0;
      p.roughness = 0.08;
      p.blend_w = 20.0;
      p.speed_limit = 15.0;
      p.stop_probability = 0.05;
      break;
  }
  if (type == SceneType::kHighway) {
    p.road_half = 0.3 + 1.0 + p.lanes_per_direction * p.lane_w + 2.5;
    p.corridor_half = p.road_half + 1.0;
  } else if (type == SceneType::kRural) {
    p.road_half = p.lane_w;
    p.corridor_half = p.road_half + 0.8;
  } else {
    p.road_half = p.lanes_per_direction * p.lane_w + p.parking_w;
    p.corridor_half = p.road_half + p.sidewalk_w;
    p.verge_end_h = p.curb_h - 0.02;
  }
  p.min_turn_radius = p.corridor_half + p.verge_w + 4.0;
  return p;
}

/// The cross section of a road of type `type`; `mouth_left` / `mouth_right` flatten that side to road level where
/// a cross street joins.
CrossSection cross_section(SceneType type, const TypeParams& p, bool mouth_left, bool mouth_right) {
  CrossSection cs;
  const double R = p.road_half, C = p.corridor_half, V = p.verge_w;
  if (type == SceneType::kUrban || type == SceneType::kResidential) {
    const double e = p.curb_h;
    const double er = mouth_right ? -0.02 : e, el = mouth_left ? -0.02 : e;
    const Material side_r = mouth_right ? Material::kAsphalt : Material::kConcrete;
    const Material side_l = mouth_left ? Material::kAsphalt : Material::kConcrete;
    cs.add(-(C + V), mouth_right ? -0.04 - p.cross_slope * R : e - 0.02 - p.cross_slope * R,
           mouth_right ? Material::kAsphalt : p.verge_material);
    cs.add(-C, er - p.cross_slope * R, side_r);
    const double g = -p.cross_slope * R;  // gutter below the crown
    cs.add(-R, er + g, side_r);           // curb face
    cs.add(-R, g, Material::kAsphalt);
    cs.add(0.0, 0.0, Material::kAsphalt);
    cs.add(R, g, side_l);  // curb face
    cs.add(R, el + g, side_l);
    cs.add(C, el - p.cross_slope * R, mouth_left ? Material::kAsphalt : p.verge_material);
    cs.add(C + V, (mouth_left ? -0.04 : e - 0.02) - p.cross_slope * R, Material::kAsphalt);
  } else if (type == SceneType::kHighway) {
    const double g = -p.cross_slope * (R - 0.3);
    cs.add(-(C + V), p.verge_end_h + g, Material::kGrass);
    cs.add(-C, g, Material::kGravel);
    cs.add(-R, g, Material::kAsphalt);
    // New-Jersey median barrier.
    cs.add(-0.3, 0.0, Material::kConcrete);
    cs.add(-0.2, 0.08, Material::kConcrete);
    cs.add(-0.08, 0.81, Material::kConcrete);
    cs.add(0.08, 0.81, Material::kConcrete);
    cs.add(0.2, 0.08, Material::kConcrete);
    cs.add(0.3, 0.0, Material::kAsphalt);
    cs.add(R, g, Material::kGravel);
    cs.add(C, g, Material::kGrass);
    cs.add(C + V, p.verge_end_h + g, Material::kGrass);
  } else {
    const double g = -p.cross_slope * R;
    cs.add(-(C + V), p.verge_end_h + g, Material::kGrass);
    cs.add(-C, -0.03 + g, Material::kGravel);
    cs.add(-R, g, Material::kAsphalt);
    cs.add(0.0, 0.0, Material::kAsphalt);
    cs.add(R, g, Material::kGravel);
    cs.add(C, -0.03 + g, Material::kGrass);
    cs.add(C + V, p.verge_end_h + g, Material::kGrass);
  }
  return cs;
}

/// Sweeps a cross section along a route over [s0, s1] with stations every `ds` metres.
void sweep(TriangleMesh& mesh, const Route& route, double s0, double s1, double ds,
           const std::function<CrossSection(double)>& cs_at, double z_offset = 0.0) {
  if (s1 <= s0) return;
  const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / ds)));
  std::vector<uint32_t> prev;
  CrossSection prev_cs;
  for (int k = 0; k <= n; ++k) {
    const double s = s0 + (s1 - s0) * k / n;
    const RoutePoint rp = route.at(s);
    const CrossSection cs = cs_at(s);
    std::vector<uint32_t> cur;
    cur.reserve(cs.lateral.size());
    for (std::size_t j = 0; j < cs.lateral.size(); ++j) {
      const Eigen::Vector2d xy = rp.offset(cs.lateral[j]);
      cur.push_back(mesh.add_vertex({xy.x(), xy.y(), rp.z_m + cs.height[j] + z_offset}));
    }
    if (k > 0 && prev.size() == cur.size()) {
      for (std::size_t j = 0; j + 1 < cur.size(); ++j) {
        mesh.add_triangle(prev[j], prev[j + 1], cur[j + 1], prev_cs.material[j]);
        mesh.add_triangle(prev[j], cur[j + 1], cur[j], prev_cs.material[j]);
      }
    }
    prev = std::move(cur);
    prev_cs = cs;
  }
}

/// A flat strip (lane marking) or a vertical band (guard rail, sound wall) swept along the route.
CrossSection strip(double l0, double h0, double l1, double h1, Material m) {
  CrossSection cs;
  cs.add(l0, h0, m);
  cs.add(l1, h1, m);
  return cs;
}

// ---------------------------------------------------------------------------------------------------------------
// Occupancy of the ground plane (0.5 m cells): roads first, then every object's footprint, so nothing overlaps.

class Occupancy {
 public:
  bool free(const Transform& T, double x0, double x1, double y0, double y1) const {
    bool ok = true;
    visit(T, x0, x1, y0, y1, [&](int64_t key) { ok = ok && cells_.count(key) == 0; });
    return ok;
  }
  void mark(const Transform& T, double x0, double x1, double y0, double y1) {
    visit(T, x0, x1, y0, y1, [&](int64_t key) { cells_.insert(key); });
  }
  void mark_point(const Eigen::Vector2d& p) { cells_.insert(key(p)); }
  bool free_point(const Eigen::Vector2d& p) const { return cells_.count(key(p)) == 0; }

 private:
  static int64_t key(const Eigen::Vector2d& p) {
    const int64_t ix = static_cast<int64_t>(std::floor(2.0 * p.x())),
                  iy = static_cast<int64_t>(std::floor(2.0 * p.y()));
    return (ix << 32) ^ (iy & 0xFFFFFFFFll);
  }
  template <typename F>
  static void visit(const Transform& T, double x0, double x1, double y0, double y1, F&& f) {
    for (double x = x0; x <= x1 + 0.249; x += 0.25)
      for (double y = y0; y <= y1 + 0.249; y += 0.25) {
        const Eigen::Vector3d w = T * Eigen::Vector3d(std::min(x, x1), std::min(y, y1), 0.0);
        f(key(w.head<2>()));
      }
  }
  std::unordered_set<int64_t> cells_;
};

// A sample of a road's centre line: what the terrain blends towards near roads.
struct Station {
  Eigen::Vector2d xy;
  double z_road = 0.0;
  double corridor_half = 0.0;  ///< to the outer edge of the sidewalk / shoulder
  double verge_w = 2.5;
  double base_h = 0.0;  ///< terrain height (relative to the road) under the verge
};

struct TerrainWave {
  Eigen::Vector2d k;  ///< wave vector, rad/m
  double amp = 0.0, phase = 0.0;
};

// ---------------------------------------------------------------------------------------------------------------

class WorldBuilder {
 public:
  WorldBuilder(const WorldOptions& o, uint64_t seed) : o_(o), seed_(seed), rng_(splitmix(seed)) {}

  World build() {
    World w;
    w.type = o_.type;
    p_ = params_for(o_.type, rng_);
    make_route(w);
    make_drive(w);
    type_ = o_.type;
    route_ = &w.route;
    add_main_stations();
    add_cross_streets();
    build_station_index();
    build_roads();
    switch (type_) {
      case SceneType::kUrban:
        urban();
        break;
      case SceneType::kResidential:
        residential();
        break;
      case SceneType::kHighway:
        highway();
        break;
      case SceneType::kRural:
        rural();
        break;
    }
    terrain();
    agents(w);
    w.static_mesh = std::move(mesh_);
    w.stats = stats_;
    return w;
  }

 private:
  // --- route and drive -------------------------------------------------------------------------------------
  void make_route(World& w) {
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
    while (total < needed) {
      double straight = 0;
      switch (o_.type) {
        case SceneType::kUrban:
          straight = rng_.uniform(60, 200);
          pieces.push_back({straight, 0.0});
          total += straight;
          if (rng_.uniform01() < 0.65)
            turn(M_PI / 2, rng_.uniform(18, 26));
          else
            turn(rng_.uniform(8, 20) * M_PI / 180, rng_.uniform(80, 200));
          break;
        case SceneType::kResidential:
          straight = rng_.uniform(40, 150);
          pieces.push_back({straight, 0.0});
          total += straight;
          if (rng_.uniform01() < 0.55)
            turn(M_PI / 2, rng_.uniform(14, 22));
          else
            turn(rng_.uniform(15, 40) * M_PI / 180, rng_.uniform(40, 120));
          break;
        case SceneType::kHighway:
          straight = rng_.uniform(200, 800);
          pieces.push_back({straight, 0.0});
          total += straight;
          turn(rng_.uniform(5, 20) * M_PI / 180, rng_.uniform(600, 1500));
          break;
        case SceneType::kRural:
          straight = rng_.uniform(20, 150);
          pieces.push_back({straight, 0.0});
          total += straight;
          turn(rng_.uniform(10, 60) * M_PI / 180, rng_.uniform(60, 300));
          break;
      }
    }
    std::vector<ElevationWave> elevation;
    for (int k = 0; k < 3; ++k)
      elevation.push_back({p_.elevation_amp / (1 << k) * rng_.uniform(0.5, 1.0),
                           p_.elevation_wavelength / (1 << k) * rng_.uniform(0.7, 1.3), rng_.uniform(0, 2 * M_PI)});
    w.route = Route({0.0, 0.0}, rng_.uniform(-M_PI, M_PI), 0.0, pieces, elevation);
  }

  void make_drive(World& w) {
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

  /// Distance of lane k's centre from the centre line (same on both sides).
  double lane_centre(int k) const {
    const double inner = o_.type == SceneType::kHighway ? 1.3 : 0.0;
    return inner + (k + 0.5) * p_.lane_w;
  }

  // --- stations, cross streets, road surfaces -----------------------------------------------------------------
  void add_main_stations() {
    for (double s = s_lo_; s <= s_hi_; s += 0.5) {
      const RoutePoint rp = route_->at(s);
      stations_.push_back({rp.xy, rp.z_m, p_.corridor_half, p_.verge_w, p_.verge_end_h + gutter(p_) - 0.05});
    }
    for (double s = s_lo_; s <= s_hi_; s += 0.25) mark_corridor(route_->at(s), p_.corridor_half + p_.verge_w);
  }

  void mark_corridor(const RoutePoint& rp, double half) {
    for (double l = -half; l <= half; l += 0.25) occupancy_.mark_point(rp.offset(l));
  }

  struct Mouth {
    int side;
    double s0, s1;
  };
  struct Stub {
    Route route;
    int side;
    double s_main;
  };

  bool in_mouth(double s, int side) const {
    for (const auto& m : mouths_)
      if (m.side == side && s >= m.s0 && s <= m.s1) return true;
    return false;
  }

  void add_cross_streets() {
    if (type_ != SceneType::kUrban && type_ != SceneType::kResidential) return;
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

  void build_station_index() {
    station_xyz_.reserve(stations_.size());
    for (const auto& s : stations_)
      station_xyz_.emplace_back(static_cast<float>(s.xy.x()), static_cast<float>(s.xy.y()), 0.0f);
    kd_ = std::make_unique<KdTree>(station_xyz_);
    for (int k = 0; k < 3; ++k) {
      const double a = rng_.uniform(0, 2 * M_PI);
      const double wl = (k == 0 ? 300.0 : k == 1 ? 120.0 : 45.0) * rng_.uniform(0.7, 1.3);
      waves_.push_back({Eigen::Vector2d(std::cos(a), std::sin(a)) * (2 * M_PI / wl), p_.hills_amp / (1 << k),
                        rng_.uniform(0, 2 * M_PI)});
    }
  }

  /// Height of the natural terrain relative to the nearest road, without the road's influence.
  double hills(const Eigen::Vector2d& xy) const {
    double h = 0.0;
    for (const auto& w : waves_) h += w.amp * std::sin(w.k.dot(xy) + w.phase);
    return h;
  }

  /// The ground height at xy: the road corridor's base near roads, blending into the hills further away.
  double ground_z(const Eigen::Vector2d& xy, double* dist_out = nullptr, const Station** st_out = nullptr) const {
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

  void build_roads() {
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

  /// Height of the main road's surface at `lateral` (crowned).
  double surface(double lateral) const { return road_surface_offset(p_.cross_slope, p_.crown, lateral); }
  static double gutter(const TypeParams& p) { return road_surface_offset(p.cross_slope, p.crown, p.road_half); }

  CrossSection marking(double lateral, double width) const {
    const double l0 = lateral - width / 2, l1 = lateral + width / 2;
    return strip(l0, surface(l0) + 0.005, l1, surface(l1) + 0.005, Material::kLaneMarking);
  }
  void dashed(const Route& r, double s0, double s1, double lateral, double on, double off, double width) {
    for (double s = s0; s + on <= s1; s += on + off)
      sweep(mesh_, r, s, s + on, on, [&](double) { return marking(lateral, width); });
  }
  void solid(const Route& r, double s0, double s1, double lateral, double width) {
    sweep(mesh_, r, s0, s1, 2.0, [&](double) { return marking(lateral, width); });
  }

  void lane_markings() {
    const double lo = s_lo_, hi = s_hi_;
    switch (type_) {
      case SceneType::kUrban:
      case SceneType::kResidential:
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

  // --- placement -----------------------------------------------------------------------------------------------
  /// Frame of a roadside object at arc length s on `side` (+1 left, -1 right), `lateral` metres from the centre
  /// line: local x along the traffic on that side, local y towards the road; origin shifted `along` along local x.
  Transform roadside_frame(const Route& r, double s, int side, double lateral, double along = 0.0) const {
    const RoutePoint rp = r.at(s);
    const double yaw = rp.heading_rad + (side > 0 ? M_PI : 0.0);
    const Eigen::Vector2d dir(std::cos(yaw), std::sin(yaw));
    const Eigen::Vector2d xy = rp.offset(side * lateral) + along * dir;
    Transform T = Transform::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
    return T;
  }

  /// Places `local` at frame T, its base at the lowest ground height under the footprint corners (sunk a little,
  /// as foundations are).
  void place(TriangleMesh local, Transform T, double x0, double x1, double y0, double y1, double sink = 0.1) {
    double z = std::numeric_limits<double>::infinity();
    for (double x : {x0, x1})
      for (double y : {y0, y1}) z = std::min(z, ground_z((T * Eigen::Vector3d(x, y, 0)).head<2>()));
    T.translation().z() = z - sink;
    local.transform(T);
    mesh_.append(local);
  }

  /// Places a small object (pole, tree, sign) at T's origin on the ground if the cell is free.
  bool place_small(TriangleMesh local, const Transform& T, double radius = 0.5, bool check = true) {
    if (check && !occupancy_.free(T, -radius, radius, -radius, radius)) return false;
    occupancy_.mark(T, -radius, radius, -radius, radius);
    place(std::move(local), T, 0, 0, 0, 0, 0.05);
    return true;
  }

  /// Claims a footprint (local rectangle) when it is free. The test is inset by 0.4 m: the cells are not aligned
  /// with the road, and neighbouring buildings may touch.
  bool try_footprint(const Transform& T, double x0, double x1, double y0, double y1) {
    const double in = std::min({0.4, 0.25 * (x1 - x0), 0.25 * (y1 - y0)});
    if (!occupancy_.free(T, x0 + in, x1 - in, y0 + in, y1 - in)) return false;
    occupancy_.mark(T, x0 + in, x1 - in, y0 + in, y1 - in);
    return true;
  }

  double density(double per_km) const { return per_km * o_.density_scale; }

  void street_furniture(double light_spacing, double tree_spacing, double tree_lateral, double sign_per_km) {
    // Street lights near the curb, trees along the sidewalk, signs.
    for (int side : {-1, 1}) {
      const double phase = rng_.uniform(0, light_spacing);
      for (double s = s_lo_ + phase; s < s_hi_; s += light_spacing * rng_.uniform(0.9, 1.1)) {
        if (in_mouth(s, side)) continue;
        const auto T = roadside_frame(*route_, s, side, p_.road_half + 0.4);
        if (place_small(objects::street_light(rng_), T, 0.3, false)) ++stats_.poles;
      }
      // Tree-lined streets (most of KITTI's): crowns over the sidewalk catch the upper beams along the street.
      if (tree_spacing > 0 && rng_.uniform01() < 0.85) {
        for (double s = s_lo_ + rng_.uniform(0, tree_spacing); s < s_hi_; s += tree_spacing * rng_.uniform(0.8, 1.25)) {
          if (in_mouth(s, side) || rng_.uniform01() < 0.1) continue;
          const auto T = roadside_frame(*route_, s, side, tree_lateral);
          if (place_small(objects::tree(rng_, false, rng_.uniform(0.8, 1.3)), T, 0.4, false)) ++stats_.trees;
        }
      }
      const double n_signs = density(sign_per_km) * (s_hi_ - s_lo_) / 1000.0;
      for (int k = 0; k < static_cast<int>(n_signs); ++k) {
        const double s = rng_.uniform(s_lo_, s_hi_);
        if (in_mouth(s, side)) continue;
        const auto T = roadside_frame(*route_, s, side, p_.road_half + 0.3);
        if (place_small(objects::traffic_sign(rng_), T, 0.2, false)) ++stats_.signs;
      }
    }
    // Signs at the cross streets.
    for (const auto& st : stubs_) {
      if (rng_.uniform01() < 0.6) {
        const auto T =
            roadside_frame(*route_, st.s_main - (stub_params_.corridor_half + 0.5), st.side, p_.road_half + 0.3);
        if (place_small(objects::traffic_sign(rng_), T, 0.2, false)) ++stats_.signs;
      }
    }
  }

  void parked_cars(double occupancy) {
    if (p_.parking_w <= 0.0) return;
    for (int side : {-1, 1}) {
      double s = s_lo_ + rng_.uniform(0, 10);
      while (s < s_hi_) {
        const bool van = rng_.uniform01() < 0.12;
        TriangleMesh car = objects::car(rng_, van);
        const double len = van ? 5.6 : 4.9;
        if (!in_mouth(s, side) && !in_mouth(s + len, side) && route_->at(s).curvature_1pm == 0.0 &&
            rng_.uniform01() < occupancy) {
          Transform T = roadside_frame(*route_, s + len / 2, side, p_.road_half - p_.parking_w / 2);
          T.translation().z() = route_->at(s + len / 2).z_m + surface(p_.road_half - p_.parking_w / 2);
          car.transform(T);
          mesh_.append(car);
          ++stats_.parked_cars;
        }
        s += len + rng_.uniform(0.6, 3.0);
      }
    }
  }

  // Random positions beside the road: arc length, side, lateral distance from the centre line.
  struct Spot {
    double s;
    int side;
    double lateral;
  };
  Spot random_spot(double lat_min, double lat_max) {
    return {rng_.uniform(s_lo_, s_hi_), rng_.uniform01() < 0.5 ? -1 : 1, rng_.uniform(lat_min, lat_max)};
  }

  void scatter_vegetation(double trees_per_km, double bushes_per_km, double lat_min, double lat_max,
                          double conifer_share, bool clustered) {
    const double km = (s_hi_ - s_lo_) / 1000.0;
    const int n_trees = static_cast<int>(density(trees_per_km) * km);
    for (int k = 0; k < n_trees; ++k) {
      Spot sp = random_spot(lat_min, lat_max);
      const int cluster = clustered && rng_.uniform01() < 0.5 ? 3 + static_cast<int>(rng_.uniform_index(8)) : 1;
      for (int c = 0; c < cluster; ++c) {
        const double s = sp.s + (c ? rng_.uniform(-12, 12) : 0.0);
        const double lat = sp.lateral + (c ? rng_.uniform(-8, 8) : 0.0);
        if (lat < lat_min || s < s_lo_ || s > s_hi_) continue;
        const auto T = roadside_frame(*route_, s, sp.side, lat);
        if (place_small(objects::tree(rng_, rng_.uniform01() < conifer_share, rng_.uniform(0.7, 1.3)), T, 0.8))
          ++stats_.trees;
      }
    }
    const int n_bushes = static_cast<int>(density(bushes_per_km) * km);
    for (int k = 0; k < n_bushes; ++k) {
      const Spot sp = random_spot(lat_min, lat_max);
      const auto T = roadside_frame(*route_, sp.s, sp.side, sp.lateral);
      if (place_small(objects::bush(rng_, rng_.uniform(0.7, 1.4)), T, 0.6)) ++stats_.bushes;
    }
  }

  /// The frame at a random spot beside the road, aligned with the road there.
  Transform spot_frame(const Spot& sp, double along = 0.0) const {
    return roadside_frame(*route_, sp.s, sp.side, sp.lateral, along);
  }

  /// Fills the free land behind the first row with more buildings, as the blocks of a town do: they close the
  /// ends of streets and show through gaps.
  void fill_buildings(double per_km, double lat_min, double lat_max, double height_scale) {
    const int n = static_cast<int>(density(per_km) * (s_hi_ - s_lo_) / 1000.0);
    for (int k = 0; k < n; ++k) {
      const Spot sp = random_spot(lat_min, lat_max);
      objects::BuildingSpec b = objects::random_building(rng_, rng_.uniform(10.0, 40.0), 25.0);
      b.height_m *= height_scale * rng_.uniform(0.8, 1.6);
      b.storefront = false;
      const Transform T = spot_frame(sp, -b.width_m / 2);
      if (try_footprint(T, 0.0, b.width_m, -b.depth_m, 0.0)) {
        place(objects::building(b), T, 0.0, b.width_m, -b.depth_m, 0.0);
        ++stats_.buildings;
      }
    }
  }

  void fill_houses(double per_km, double lat_min, double lat_max) {
    const int n = static_cast<int>(density(per_km) * (s_hi_ - s_lo_) / 1000.0);
    for (int k = 0; k < n; ++k) {
      const Spot sp = random_spot(lat_min, lat_max);
      const double W = rng_.uniform(8.0, 14.0), D = rng_.uniform(8.0, 12.0);
      const Transform T = spot_frame(sp, -W / 2);
      if (try_footprint(T, -1.0, W + 1.0, -D - 1.0, 1.0)) {
        place(objects::house(rng_, W, D), T, 0.0, W, -D, 0.0);
        ++stats_.houses;
        for (int t = 0; t < 2; ++t) {
          const Transform Tt = T * Eigen::Translation3d(rng_.uniform(-4.0, W + 4.0), rng_.uniform(-D - 8.0, 6.0), 0.0);
          if (place_small(objects::tree(rng_, rng_.uniform01() < 0.2, rng_.uniform(0.7, 1.2)), Tt, 0.6)) ++stats_.trees;
        }
      }
    }
  }

  /// Rows of trees along the road (tree lines, forest edges) over long stretches.
  void tree_lines(double share, double lat_min, double lat_max, double conifer_share) {
    for (int side : {-1, 1}) {
      double s = s_lo_ + rng_.uniform(0, 100);
      while (s < s_hi_) {
        const double run = rng_.uniform(80, 400);
        if (rng_.uniform01() < share) {
          const double lat = rng_.uniform(lat_min, lat_max);
          const int rows = 1 + static_cast<int>(rng_.uniform_index(3));
          for (int r = 0; r < rows; ++r)
            for (double u = s; u < std::min(s + run, s_hi_); u += rng_.uniform(3.5, 8.0)) {
              const auto T = roadside_frame(*route_, u, side, lat + 5.0 * r + rng_.uniform(-1.5, 1.5));
              if (place_small(objects::tree(rng_, rng_.uniform01() < conifer_share, rng_.uniform(0.8, 1.3)), T, 0.8))
                ++stats_.trees;
            }
        }
        s += run + rng_.uniform(20, 150);
      }
    }
  }

  // --- scene types ---------------------------------------------------------------------------------------------
  void urban() {
    const double front = p_.corridor_half + p_.verge_w;
    for (int side : {-1, 1}) {
      double s = s_lo_;
      while (s < s_hi_) {
        const double W = rng_.uniform(8.0, 36.0);
        const double u = rng_.uniform01();
        if (u < 0.86) {
          const double setback = rng_.uniform01() < 0.6 ? rng_.uniform(0.0, 0.4) : rng_.uniform(0.5, 3.0);
          objects::BuildingSpec b = objects::random_building(rng_, W - rng_.uniform(0.0, 0.4), 24.0);
          const Transform T = roadside_frame(*route_, s + W / 2, side, front + setback, -W / 2);
          if (try_footprint(T, 0.0, b.width_m, -b.depth_m, 0.0)) {
            place(objects::building(b), T, 0.0, b.width_m, -b.depth_m, 0.0);
            ++stats_.buildings;
          }
          // A second row behind, visible over lower buildings and through gaps.
          if (rng_.uniform01() < 0.5) {
            objects::BuildingSpec b2 = objects::random_building(rng_, W * rng_.uniform(0.6, 1.0), 20.0);
            b2.height_m *= rng_.uniform(1.0, 1.8);
            const double back = front + setback + b.depth_m + rng_.uniform(4.0, 12.0);
            const Transform T2 = roadside_frame(*route_, s + W / 2, side, back, -b2.width_m / 2);
            if (try_footprint(T2, 0.0, b2.width_m, -b2.depth_m, 0.0)) {
              place(objects::building(b2), T2, 0.0, b2.width_m, -b2.depth_m, 0.0);
              ++stats_.buildings;
            }
          }
        } else if (u < 0.94) {
          // A gap: courtyard or parking lot with a few cars and a tree.
          const int cars = static_cast<int>(rng_.uniform_index(4));
          for (int c = 0; c < cars; ++c) {
            Transform T = roadside_frame(*route_, s + 2.5 + c * 3.0, side, front + rng_.uniform(3.0, 8.0));
            T.linear() = T.linear() * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
            if (try_footprint(T, -2.5, 2.5, -1.0, 1.0)) {
              place(objects::car(rng_), T, 0, 0, 0, 0, 0.0);
              ++stats_.parked_cars;
            }
          }
          const auto T = roadside_frame(*route_, s + W / 2, side, front + rng_.uniform(2.0, 10.0));
          if (place_small(objects::tree(rng_, false), T, 0.8)) ++stats_.trees;
        } else {
          // A small park.
          for (int k = 0; k < 4; ++k) {
            const auto T = roadside_frame(*route_, s + rng_.uniform(0, W), side, front + rng_.uniform(1.0, 20.0));
            if (place_small(objects::tree(rng_, false), T, 0.8)) ++stats_.trees;
            const auto Tb = roadside_frame(*route_, s + rng_.uniform(0, W), side, front + rng_.uniform(0.5, 6.0));
            if (place_small(objects::bush(rng_), Tb, 0.6)) ++stats_.bushes;
          }
        }
        s += W + (rng_.uniform01() < 0.8 ? rng_.uniform(0.0, 0.5) : rng_.uniform(2.0, 8.0));
      }
    }
    street_furniture(rng_.uniform(25.0, 35.0), rng_.uniform(8.0, 14.0), p_.road_half + 0.55 * p_.sidewalk_w, 6.0);
    parked_cars(0.65);
    // Kiosks and bus shelters on wide sidewalks.
    if (p_.sidewalk_w > 3.5) {
      const int n = static_cast<int>(density(3.0) * (s_hi_ - s_lo_) / 1000.0);
      for (int k = 0; k < n; ++k) {
        const Spot sp = random_spot(p_.road_half + 1.0, p_.road_half + 1.1);
        const Transform T = roadside_frame(*route_, sp.s, sp.side, p_.corridor_half - 0.2);
        if (!in_mouth(sp.s, sp.side) && try_footprint(T, 0.0, 3.5, -1.4, 0.0))
          place(objects::shelter(rng_), T, 0, 3.5, -1.4, 0, 0.0);
      }
    }
    fill_buildings(120.0, p_.corridor_half + p_.verge_w + 8.0, o_.content_radius_m - 10.0, 1.2);
    scatter_vegetation(10.0, 10.0, p_.corridor_half + p_.verge_w + 2.0, 60.0, 0.1, false);
  }

  void residential() {
    const double front = p_.corridor_half + p_.verge_w;
    for (int side : {-1, 1}) {
      double s = s_lo_;
      while (s < s_hi_) {
        const double W = rng_.uniform(15.0, 28.0);
        if (rng_.uniform01() < 0.9) {
          const double setback = rng_.uniform(4.0, 11.0);
          const double Wh = rng_.uniform(8.0, std::min(14.0, W - 4.0)), Dh = rng_.uniform(8.0, 12.0);
          const double xh = rng_.uniform(1.0, W - Wh - 1.0);
          const Transform T = roadside_frame(*route_, s + W / 2, side, front + setback, -W / 2);
          Transform Th = T * Eigen::Translation3d(xh, 0.0, 0.0);
          if (try_footprint(Th, 0.0, Wh, -Dh, 0.0)) {
            place(objects::house(rng_, Wh, Dh), Th, 0.0, Wh, -Dh, 0.0);
            ++stats_.houses;
            lot_details(T, W, setback, xh, Wh, Dh);
          }
        }
        s += W + rng_.uniform(0.0, 3.0);
      }
    }
    street_furniture(rng_.uniform(30.0, 45.0), rng_.uniform(8.0, 14.0), p_.corridor_half + 1.2, 4.0);
    parked_cars(0.5);
    if (rng_.uniform01() < 0.4) {
      for (double s = s_lo_ + rng_.uniform(0, 40); s < s_hi_; s += rng_.uniform(35, 50)) {
        const auto T = roadside_frame(*route_, s, -1, p_.corridor_half + 0.8);
        if (!in_mouth(s, -1) && place_small(objects::utility_pole(rng_), T, 0.3)) ++stats_.poles;
      }
    }
    fill_houses(90.0, front + 22.0, o_.content_radius_m - 10.0);
    scatter_vegetation(40.0, 20.0, front + 14.0, 90.0, 0.25, false);
  }

  // Fences, hedges, driveway, garage, car, yard trees and bushes of one residential lot (T: lot frame at the
  // house front line, x along the lot, y towards the road).
  void lot_details(const Transform& T, double W, double setback, double xh, double Wh, double Dh) {
    const double xd = rng_.uniform01() < 0.5 ? std::max(0.2, xh - 3.6) : std::min(W - 3.2, xh + Wh + 0.3);
    // Driveway from the verge to the house.
    {
      TriangleMesh d;
      const Eigen::Vector3d a = T * Eigen::Vector3d(xd, setback, 0), b = T * Eigen::Vector3d(xd + 3.0, setback, 0),
                            c = T * Eigen::Vector3d(xd + 3.0, -6.0, 0), e = T * Eigen::Vector3d(xd, -6.0, 0);
      auto lift = [&](Eigen::Vector3d v) {
        v.z() = ground_z(v.head<2>()) + 0.04;
        return v;
      };
      d.add_quad(lift(a), lift(b), lift(c), lift(e), Material::kConcrete);
      mesh_.append(d);
      occupancy_.mark(T, xd, xd + 3.0, -6.0, setback);
    }
    if (rng_.uniform01() < 0.45) {
      TriangleMesh car = objects::car(rng_);
      Transform Tc = T * Eigen::Translation3d(xd + 1.5, setback * 0.5, 0.0) *
                     Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ());
      place(car, Tc, 0, 0, 0, 0, -0.04);
      ++stats_.parked_cars;
    }
    if (rng_.uniform01() < 0.35) {
      const Transform Tg = T * Eigen::Translation3d(xd - 0.2, -6.0, 0.0);
      if (try_footprint(Tg, 0.0, 3.4, -6.0, 0.0)) {
        TriangleMesh g;
        g.add_prism(Transform::Identity(), {{0, -6}, {3.4, -6}, {3.4, 0}, {0, 0}}, 0.0, 2.7, Material::kFacade,
                    Material::kRoof, static_cast<float>(rng_.uniform(0.6, 1.4)));
        place(g, Tg, 0, 3.4, -6, 0);
      }
    }
    // Front boundary: fence, hedge or open lawn; a gap at the driveway.
    const double u = rng_.uniform01();
    const double yf = setback - 0.4;
    auto boundary = [&](double x0, double x1) {
      if (x1 - x0 < 1.0) return;
      const Transform Tf = T * Eigen::Translation3d(x0, yf, 0.0);
      if (u < 0.45) {
        place(objects::fence(rng_, x1 - x0, rng_.uniform(0.8, 1.4), 2.0, rng_.uniform01() < 0.4), Tf, 0, x1 - x0, 0, 0,
              0.05);
      } else if (u < 0.7) {
        place(objects::hedge(rng_, x1 - x0, rng_.uniform(0.8, 1.8)), Tf, 0, x1 - x0, 0, 0, 0.05);
        ++stats_.bushes;
      }
    };
    boundary(0.0, xd - 0.3);
    boundary(xd + 3.3, W);
    // Side fences between lots (repetitive structure along the street).
    if (u < 0.45 && rng_.uniform01() < 0.6) {
      Transform Ts = T * Eigen::Translation3d(0.0, yf, 0.0) * Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ());
      place(objects::fence(rng_, setback + Dh + 8.0, 1.6, 2.5, true), Ts, 0, setback + Dh, 0, 0, 0.05);
    }
    const int n_bushes = 1 + static_cast<int>(rng_.uniform_index(5));
    for (int k = 0; k < n_bushes; ++k) {
      const Transform Tb = T * Eigen::Translation3d(xh + rng_.uniform(0.5, Wh - 0.5), rng_.uniform(0.8, 1.6), 0.0);
      if (place_small(objects::bush(rng_, rng_.uniform(0.5, 1.0)), Tb, 0.4)) ++stats_.bushes;
    }
    const int n_trees = static_cast<int>(rng_.uniform_index(4));
    for (int k = 0; k < n_trees; ++k) {
      const bool back = rng_.uniform01() < 0.5;
      const Transform Tt =
          T * Eigen::Translation3d(
                  rng_.uniform(0.5, W - 0.5),
                  back ? -Dh - rng_.uniform(3.0, 12.0) : rng_.uniform(1.5, std::max(1.6, setback - 1.5)), 0.0);
      if (place_small(objects::tree(rng_, rng_.uniform01() < 0.2, rng_.uniform(0.7, 1.2)), Tt, 0.6)) ++stats_.trees;
    }
  }

  void highway() {
    // Guard rails at the outer edges (W-beam band on posts), in long runs.
    for (int side : {-1, 1}) {
      double s = s_lo_;
      while (s < s_hi_) {
        const double run = rng_.uniform(150, 600);
        if (rng_.uniform01() < 0.75) {
          const double lat = side * (p_.corridor_half - 0.4);
          const double e = std::min(s + run, s_hi_);
          sweep(mesh_, *route_, s, e, 2.0, [&](double) { return strip(lat, 0.45, lat, 0.75, Material::kMetal); });
          for (double u = s; u < e; u += 2.0) {
            const auto T = roadside_frame(*route_, u, side, p_.corridor_half - 0.5);
            place_small(
                [] {
                  TriangleMesh post;
                  post.add_box(Transform(Eigen::Translation3d(0, 0, 0.38)), {0.04, 0.06, 0.38}, Material::kMetal);
                  return post;
                }(),
                T, 0.1, false);
          }
        }
        s += run + rng_.uniform(20, 200);
      }
      // Sound walls on some stretches.
      s = s_lo_ + rng_.uniform(0, 300);
      while (s < s_hi_) {
        const double run = rng_.uniform(100, 400);
        if (rng_.uniform01() < 0.45) {
          const double lat = side * (p_.corridor_half + p_.verge_w + 2.0);
          const double h = rng_.uniform(2.5, 5.0);
          const double e = std::min(s + run, s_hi_);
          sweep(mesh_, *route_, s, e, 2.0, [&](double) { return strip(lat, -0.5, lat, h, Material::kConcrete); });
          for (double u = s; u < e; u += 1.0) occupancy_.mark_point(route_->at(u).offset(lat));
        }
        s += run + rng_.uniform(100, 500);
      }
    }
    // Lights on the median barrier.
    for (double s = s_lo_ + rng_.uniform(0, 50); s < s_hi_; s += rng_.uniform(40, 60)) {
      TriangleMesh l = objects::street_light(rng_);
      TriangleMesh l2 = l;
      l2.transform(Transform(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ())));
      l.append(l2);
      const auto T = roadside_frame(*route_, s, -1, 0.0);
      Transform Tz = T;
      Tz.translation().z() = route_->at(s).z_m + surface(0.0) + 0.81;
      l.transform(Tz);
      mesh_.append(l);
      ++stats_.poles;
    }
    // Gantries.
    for (double s = s_lo_ + rng_.uniform(50, 400); s < s_hi_; s += rng_.uniform(400, 900)) {
      TriangleMesh g = objects::sign_gantry(rng_, 2.0 * p_.corridor_half);
      const RoutePoint rp = route_->at(s);
      Transform T = Transform::Identity();
      T.linear() = Eigen::AngleAxisd(rp.heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      T.translation() = Eigen::Vector3d(rp.xy.x(), rp.xy.y(), rp.z_m);
      g.transform(T);
      mesh_.append(g);
      ++stats_.signs;
    }
    street_furniture(1e9, 0.0, 0.0, 3.0);
    tree_lines(0.85, p_.corridor_half + p_.verge_w + 6.0, 35.0, 0.3);
    tree_lines(0.6, 40.0, 80.0, 0.4);  // forest edges further out close the horizon
    scatter_vegetation(100.0, 40.0, p_.corridor_half + p_.verge_w + 6.0, 120.0, 0.3, true);
  }

  void rural() {
    // Utility poles along one side.
    const int pole_side = rng_.uniform01() < 0.5 ? -1 : 1;
    if (rng_.uniform01() < 0.7) {
      for (double s = s_lo_ + rng_.uniform(0, 50); s < s_hi_; s += rng_.uniform(40, 60)) {
        const auto T = roadside_frame(*route_, s, pole_side, p_.corridor_half + p_.verge_w + 1.0);
        if (place_small(objects::utility_pole(rng_), T, 0.3)) ++stats_.poles;
      }
    }
    // Field fences and hedgerows in runs.
    for (int side : {-1, 1}) {
      double s = s_lo_ + rng_.uniform(0, 100);
      while (s < s_hi_) {
        const double run = rng_.uniform(40, 200);
        const double u = rng_.uniform01();
        const double lat = p_.corridor_half + p_.verge_w + rng_.uniform(1.5, 6.0);
        if (u < 0.4) {
          for (double a = s; a < std::min(s + run, s_hi_) - 8.0; a += 8.0) {
            const auto T = roadside_frame(*route_, a, side, lat);
            if (try_footprint(T, 0, 8, -0.2, 0.2))
              place(objects::fence(rng_, 8.0, 1.2, 2.7, false), T, 0, 8, 0, 0, 0.05);
          }
        } else if (u < 0.65) {
          for (double a = s; a < std::min(s + run, s_hi_) - 6.0; a += 6.0) {
            const auto T = roadside_frame(*route_, a, side, lat + 1.0);
            if (try_footprint(T, 0, 6, -0.6, 0.6)) {
              place(objects::hedge(rng_, 6.0, rng_.uniform(1.2, 2.8)), T, 0, 6, 0, 0, 0.05);
              ++stats_.bushes;
            }
          }
        }
        s += run + rng_.uniform(10, 120);
      }
    }
    // Farms.
    const int n_barns = static_cast<int>(density(2.0) * (s_hi_ - s_lo_) / 1000.0 + rng_.uniform01());
    for (int k = 0; k < n_barns; ++k) {
      const Spot sp = random_spot(20.0, 70.0);
      const Transform T = roadside_frame(*route_, sp.s, sp.side, sp.lateral);
      if (try_footprint(T, -1.0, 30.0, -16.0, 1.0)) {
        place(objects::barn(rng_), T, 0, 28, -14, 0);
        ++stats_.buildings;
      }
    }
    street_furniture(1e9, 0.0, 0.0, 2.0);
    tree_lines(0.8, p_.corridor_half + p_.verge_w + 3.0, 25.0, 0.35);
    scatter_vegetation(150.0, 150.0, p_.corridor_half + p_.verge_w + 1.0, 100.0, 0.35, true);
  }

  // --- terrain -------------------------------------------------------------------------------------------------
  double roughness(int64_t ix, int64_t iy) const {
    const uint64_t h =
        splitmix(seed_ ^ splitmix(static_cast<uint64_t>(ix) * 0x9E37ull ^ static_cast<uint64_t>(iy) << 20));
    return p_.roughness * (static_cast<double>(h >> 11) * 0x1.0p-53 * 2.0 - 1.0);
  }

  void terrain() {
    Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
    for (const auto& s : stations_) {
      lo = lo.cwiseMin(s.xy);
      hi = hi.cwiseMax(s.xy);
    }
    const double R = o_.content_radius_m, c = o_.terrain_cell_m;
    lo -= Eigen::Vector2d(R, R);
    hi += Eigen::Vector2d(R, R);
    const int64_t x0 = static_cast<int64_t>(std::floor(lo.x() / c)), y0 = static_cast<int64_t>(std::floor(lo.y() / c));
    const int64_t nx = static_cast<int64_t>(std::ceil((hi.x() - lo.x()) / c)) + 1;
    const int64_t ny = static_cast<int64_t>(std::ceil((hi.y() - lo.y()) / c)) + 1;
    // Coarse blocks first: skip the empty parts of the bounding box without a k-d tree query per cell.
    const int64_t B = 10;
    std::vector<uint32_t> vindex(static_cast<std::size_t>((nx + 1) * (ny + 1)), UINT32_MAX);
    auto vertex = [&](int64_t i, int64_t j) {
      uint32_t& v = vindex[static_cast<std::size_t>(j * (nx + 1) + i)];
      if (v == UINT32_MAX) {
        const Eigen::Vector2d xy((x0 + i) * c, (y0 + j) * c);
        v = mesh_.add_vertex({xy.x(), xy.y(), ground_z(xy) + roughness(x0 + i, y0 + j)});
      }
      return v;
    };
    for (int64_t bj = 0; bj < ny; bj += B)
      for (int64_t bi = 0; bi < nx; bi += B) {
        const Eigen::Vector2d centre((x0 + bi + B / 2.0) * c, (y0 + bj + B / 2.0) * c);
        double d = 0;
        ground_z(centre, &d);
        if (d > R + B * c) continue;
        for (int64_t j = bj; j < std::min(bj + B, ny); ++j)
          for (int64_t i = bi; i < std::min(bi + B, nx); ++i) {
            for (int tri = 0; tri < 2; ++tri) {
              // Triangle centroids decide: inside a road corridor (covered by the road mesh) or beyond the radius.
              const Eigen::Vector2d cen((x0 + i + (tri ? 2.0 : 1.0) / 3.0) * c, (y0 + j + (tri ? 1.0 : 2.0) / 3.0) * c);
              double dc = 0;
              const Station* st = nullptr;
              ground_z(cen, &dc, &st);
              if (dc > R || dc < st->corridor_half + 1.0) continue;
              if (tri == 0)
                mesh_.add_triangle(vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1), p_.terrain_material);
              else
                mesh_.add_triangle(vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1), p_.terrain_material);
            }
          }
      }
  }

  // --- agents --------------------------------------------------------------------------------------------------
  void agents(World& w) {
    const double km = (s_hi_ - s_lo_) / 1000.0;
    double per_lane_km = 0, v_lo = 0, v_hi = 0, peds_km = 0;
    switch (type_) {
      case SceneType::kUrban:
        per_lane_km = 8;
        v_lo = 5;
        v_hi = 13;
        peds_km = 40;
        break;
      case SceneType::kResidential:
        per_lane_km = 3;
        v_lo = 4;
        v_hi = 11;
        peds_km = 10;
        break;
      case SceneType::kHighway:
        per_lane_km = 8;
        v_lo = 18;
        v_hi = 32;
        peds_km = 0;
        break;
      case SceneType::kRural:
        per_lane_km = 2;
        v_lo = 9;
        v_hi = 22;
        peds_km = 1;
        break;
    }
    auto car_agent = [&](double lateral, int direction) {
      Agent a;
      a.kind = AgentKind::kCar;
      a.mesh = objects::car(rng_, rng_.uniform01() < 0.1);
      a.lateral_m = lateral;
      a.height_m = surface(lateral);
      a.direction = direction;
      a.speed_mps = rng_.uniform(v_lo, v_hi);
      a.speed_wave_m = rng_.uniform(0.0, 6.0);
      a.speed_wave_period_s = rng_.uniform(8.0, 25.0);
      a.speed_wave_phase_rad = rng_.uniform(0, 2 * M_PI);
      return a;
    };
    for (int dir : {1, -1})
      for (int lane = 0; lane < p_.lanes_per_direction; ++lane) {
        const double lateral = -dir * lane_centre(lane);
        if (dir == 1 && lane == ego_lane_) {
          // The ego lane: a lead car and sometimes one behind, keeping their distance.
          if (rng_.uniform01() < 0.6) {
            Agent a = car_agent(lateral, 1);
            a.follows_ego = true;
            a.s0_m = rng_.uniform(14.0, 40.0);
            a.speed_wave_m = rng_.uniform(1.0, 5.0);
            w.agents.push_back(std::move(a));
          }
          if (rng_.uniform01() < 0.4) {
            Agent a = car_agent(lateral, 1);
            a.follows_ego = true;
            a.s0_m = -rng_.uniform(14.0, 30.0);
            a.speed_wave_m = rng_.uniform(1.0, 4.0);
            w.agents.push_back(std::move(a));
          }
          continue;
        }
        const int n = static_cast<int>(density(per_lane_km) * km * rng_.uniform(0.5, 1.5));
        for (int k = 0; k < n; ++k) {
          Agent a = car_agent(lateral, dir);
          a.s0_m = rng_.uniform(s_lo_, s_hi_);
          w.agents.push_back(std::move(a));
        }
      }
    const int n_peds = static_cast<int>(density(peds_km) * km * rng_.uniform(0.5, 1.5));
    for (int k = 0; k < n_peds; ++k) {
      Agent a;
      a.kind = AgentKind::kPedestrian;
      a.mesh = objects::pedestrian(rng_);
      const int side = rng_.uniform01() < 0.5 ? -1 : 1;
      const double walk_w = std::max(0.6, p_.sidewalk_w > 0 ? p_.sidewalk_w : 0.8);
      a.lateral_m = side * (p_.road_half + 0.3 + rng_.uniform(0.0, walk_w - 0.6));
      a.height_m = p_.curb_h + gutter(p_);
      a.direction = rng_.uniform01() < 0.5 ? 1 : -1;
      a.s0_m = rng_.uniform(s_lo_, s_hi_);
      a.speed_mps = rng_.uniform01() < 0.15 ? 0.0 : rng_.uniform(0.8, 1.7);
      a.speed_wave_m = rng_.uniform(0.0, 0.5);
      a.speed_wave_period_s = rng_.uniform(3.0, 10.0);
      w.agents.push_back(std::move(a));
    }
    stats_.moving_cars = 0;
    stats_.pedestrians = 0;
    for (const auto& a : w.agents) (a.kind == AgentKind::kCar ? stats_.moving_cars : stats_.pedestrians)++;
  }

  WorldOptions o_;
  uint64_t seed_;
  Rng rng_;
  TypeParams p_, stub_params_;
  SceneType type_ = SceneType::kUrban;
  const Route* route_ = nullptr;
  double s_lo_ = 0, s_hi_ = 0;
  int ego_lane_ = 0;
  std::vector<Station> stations_;
  std::vector<Eigen::Vector3f> station_xyz_;
  std::unique_ptr<KdTree> kd_;
  std::vector<TerrainWave> waves_;
  std::vector<Mouth> mouths_;
  std::vector<Stub> stubs_;
  Occupancy occupancy_;
  TriangleMesh mesh_;
  WorldStats stats_;
};

}  // namespace

World generate_world(const WorldOptions& options, uint64_t seed) {
  if (!(options.duration_s >= 0.0)) throw Error("generate_world: negative duration");
  if (!(options.content_radius_m > 0.0 && options.terrain_cell_m > 0.0))
    throw Error("generate_world: content radius and terrain cell must be positive");
  WorldBuilder builder(options, seed);
  return builder.build();
}

}  // namespace hdmnet::sim
