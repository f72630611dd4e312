// Internal to hdmnet_sim: the procedural world's builder (generate_world, include/hdmnet/sim/world.h), declared
// here and defined by what it builds: the scene types' parameters and road cross sections (world_scene_params.cpp),
// the route, drive and roads (world_roads.cpp), object placement (world_placement.cpp), the scene types' recipes
// (world_scenes.cpp), the terrain and the agents (world_terrain.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_set>
#include <vector>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/knn.h"
#include "hdmnet/sim/world.h"

namespace hdmnet::sim::world_detail {

inline uint64_t splitmix(uint64_t x) { return splitmix64(x); }

/// The scene types whose roads have curbs, sidewalks and cross streets.
inline bool is_street(SceneType type) {
  return type == SceneType::kUrban || type == SceneType::kResidential || type == SceneType::kTown;
}

inline double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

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

class WorldBuilder;

/// A value that is `a` with probability p and `b` otherwise (one uniform draw); `a` without a draw when p >= 1.
struct Either {
  double p = 1, a = 0, b = 0;
  double draw(Rng& rng) const { return p >= 1 ? a : rng.uniform01() < p ? a : b; }
};

/// A value uniform in [lo, hi] (one draw); `lo` without a draw when the two are equal.
struct Span {
  double lo = 0, hi = 0;
  double draw(Rng& rng) const { return lo == hi ? lo : rng.uniform(lo, hi); }
};

/// A scene type as data: its road, its route, its traffic, and what stands beside its roads (the builder's member
/// that places it). One per type: WorldBuilder::recipe (world_scenes.cpp).
struct SceneRecipe {
  // The road (TypeParams), drawn in this order: lanes, lane width, parking lane, sidewalk, verge.
  Either lanes_per_direction;
  Span lane_w_m;
  Either parking_w_m;
  double curb_h_m = 0;
  Span sidewalk_w_m;
  Span verge_w_m = {2.5, 2.5};  ///< beyond the sidewalk / shoulder (town: the front gardens' edge)
  bool median_barrier = false;
  Material verge_material = Material::kGrass, terrain_material = Material::kGrass;
  double verge_end_h_m = 0;  ///< the verge's outer edge above the road (urban and residential: from the curb)
  double elevation_amp_m = 0, elevation_wavelength_m = 0, hills_amp_m = 0, roughness = 0, blend_w_m = 15;
  double speed_limit_mps = 0, stop_probability = 0, crown_m = 0;
  // The route: straights, each followed by a 90 deg corner with probability corner_p (no draw when 0), else a bend.
  Span straight_m;
  double corner_p = 0;
  Span corner_radius_m, bend_deg, bend_radius_m;
  // The traffic: cars per lane and km at speeds drawn from car_speed_mps, pedestrians per km.
  double cars_per_lane_km = 0;
  Span car_speed_mps;
  double pedestrians_per_km = 0;
  void (WorldBuilder::*populate)() = nullptr;  ///< what stands beside the roads
};

/// The road of a scene type, drawn from `rng` where its recipe draws (lanes, lane width, parking lane, sidewalk).
TypeParams params_for(SceneType type, const SceneRecipe& recipe, Rng& rng);

/// The cross section of a road of type `type`; `mouth_left` / `mouth_right` flatten that side to road level where
/// a cross street joins.
CrossSection cross_section(SceneType type, const TypeParams& p, bool mouth_left, bool mouth_right);

/// Sweeps a cross section along a route over [s0, s1] with stations every `ds` metres.
void sweep(TriangleMesh& mesh, const Route& route, double s0, double s1, double ds,
           const std::function<CrossSection(double)>& cs_at, double z_offset = 0.0);

/// A flat strip (lane marking) or a vertical band (guard rail, sound wall) swept along the route.
CrossSection strip(double l0, double h0, double l1, double h1, Material m);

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

class WorldBuilder {
 public:
  WorldBuilder(const WorldOptions& o, uint64_t seed) : o_(o), seed_(seed), rng_(splitmix(seed)) {}

  World build();

  /// The recipe of a scene type (world_scenes.cpp).
  static const SceneRecipe& recipe(SceneType type);

 private:
  // --- route and drive -------------------------------------------------------------------------------------
  void make_route(World& w);

  void make_drive(World& w);

  /// Distance of lane k's centre from the centre line (same on both sides).
  double lane_centre(int k) const;

  // --- stations, cross streets, road surfaces -----------------------------------------------------------------
  void add_main_stations();

  void mark_corridor(const RoutePoint& rp, double half);

  struct Mouth {
    int side;
    double s0, s1;
  };
  struct Stub {
    Route route;
    int side;
    double s_main;
  };

  bool in_mouth(double s, int side) const;

  void add_cross_streets();

  void build_station_index();

  /// Height of the natural terrain relative to the nearest road, without the road's influence.
  double hills(const Eigen::Vector2d& xy) const;

  /// The ground height at xy: the road corridor's base near roads, blending into the hills further away.
  double ground_z(const Eigen::Vector2d& xy, double* dist_out = nullptr, const Station** st_out = nullptr) const;

  void build_roads();

  /// Height of the main road's surface at `lateral` (crowned).
  double surface(double lateral) const { return road_surface_offset(p_.cross_slope, p_.crown, lateral); }
  static double gutter(const TypeParams& p) { return road_surface_offset(p.cross_slope, p.crown, p.road_half); }

  CrossSection marking(double lateral, double width) const;
  void dashed(const Route& r, double s0, double s1, double lateral, double on, double off, double width);
  void solid(const Route& r, double s0, double s1, double lateral, double width);

  void lane_markings();

  // --- placement -----------------------------------------------------------------------------------------------
  /// Frame of a roadside object at arc length s on `side` (+1 left, -1 right), `lateral` metres from the centre
  /// line: local x along the traffic on that side, local y towards the road; origin shifted `along` along local x.
  Transform roadside_frame(const Route& r, double s, int side, double lateral, double along = 0.0) const;

  /// Places `local` at frame T, its base at the lowest ground height under the footprint corners (sunk a little,
  /// as foundations are).
  void place(TriangleMesh local, Transform T, double x0, double x1, double y0, double y1, double sink = 0.1);

  /// Places a small object (pole, tree, sign) at T's origin on the ground if the cell is free.
  bool place_small(TriangleMesh local, const Transform& T, double radius = 0.5, bool check = true);

  /// Claims a footprint (local rectangle) when it is free. The test is inset by 0.4 m: the cells are not aligned
  /// with the road, and neighbouring buildings may touch.
  bool try_footprint(const Transform& T, double x0, double x1, double y0, double y1);

  double density(double per_km) const { return per_km * o_.density_scale; }

  void street_furniture(double light_spacing, double tree_spacing, double tree_lateral, double sign_per_km);

  void parked_cars(double occupancy);

  // Random positions beside the road: arc length, side, lateral distance from the centre line.
  struct Spot {
    double s;
    int side;
    double lateral;
  };
  Spot random_spot(double lat_min, double lat_max);

  void scatter_vegetation(double trees_per_km, double bushes_per_km, double lat_min, double lat_max,
                          double conifer_share, bool clustered);

  /// The frame at a random spot beside the road, aligned with the road there.
  Transform spot_frame(const Spot& sp, double along = 0.0) const;

  /// Fills the free land behind the first row with more buildings, as the blocks of a town do: they close the
  /// ends of streets and show through gaps.
  void fill_buildings(double per_km, double lat_min, double lat_max, double height_scale);

  void fill_houses(double per_km, double lat_min, double lat_max);

  /// Rows of trees along the road (tree lines, forest edges) over long stretches.
  void tree_lines(double share, double lat_min, double lat_max, double conifer_share);

  // --- scene types ---------------------------------------------------------------------------------------------
  // A lot of width W at arc length s beside a street, from `front` (the verge's outer edge) back: a courtyard or
  // parking lot with up to max_cars - 1 cars side by side and a tree; or a green of `trees` trees and as many bushes.
  void courtyard(double s, double W, int side, double front, int max_cars, Span car_lateral, Span tree_lateral);
  void green(double s, double W, int side, double front, int trees, Span tree_lateral, Span bush_lateral);

  void urban();

  void residential();

  // Fences, hedges, driveway, garage, car, yard trees and bushes of one residential lot (T: lot frame at the
  // house front line, x along the lot, y towards the road).
  void lot_details(const Transform& T, double W, double setback, double xh, double Wh, double Dh);

  void highway();

  void rural();

  /// Town: apartment rows behind small front gardens with hedges and fences, street trees, parked cars.
  void town();

  // The front garden of a town building (T: frame at its facade, x along it over [0, W], y towards the road).
  void front_garden(const Transform& T, double W, double setback);

  // --- terrain -------------------------------------------------------------------------------------------------
  double roughness(int64_t ix, int64_t iy) const;

  void terrain();

  // --- agents --------------------------------------------------------------------------------------------------
  void agents(World& w);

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
  std::unique_ptr<geometry::KdTree> kd_;
  std::vector<TerrainWave> waves_;
  std::vector<Mouth> mouths_;
  std::vector<Stub> stubs_;
  Occupancy occupancy_;
  TriangleMesh mesh_;
  WorldStats stats_;
};

}  // namespace hdmnet::sim::world_detail
