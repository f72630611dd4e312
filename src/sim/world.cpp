// The procedural worlds' public functions, and the order in which the builder makes one (src/sim/world_builder.h).
#include "hdmnet/sim/world.h"

#include "hdmnet/core/error.h"
#include "world_builder.h"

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
    case SceneType::kTown:
      return "town";
  }
  return "?";
}

SceneType parse_scene_type(const std::string& name) {
  if (name == "urban") return SceneType::kUrban;
  if (name == "residential") return SceneType::kResidential;
  if (name == "highway") return SceneType::kHighway;
  if (name == "rural") return SceneType::kRural;
  if (name == "town") return SceneType::kTown;
  throw Error("unknown scene type '" + name + "' (expected urban, residential, highway, rural or town)");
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
  T.linear() = geometry::rotation_from_ypr(rp.heading_rad + (a.direction < 0 ? M_PI : 0.0),
                                           -std::atan(a.direction * rp.grade), 0.0);
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), rp.z_m + a.height_m);
  return T;
}

Transform World::ego_pose(double t) const {
  return vehicle_pose(route, ego_motion, drive.s_at(t), drive.speed_at(t), drive.accel_at(t));
}

namespace world_detail {

World WorldBuilder::build() {
  World w;
  w.type = o_.type;
  p_ = params_for(o_.type, recipe(o_.type), rng_);
  make_route(w);
  make_drive(w);
  type_ = o_.type;
  route_ = &w.route;
  add_main_stations();
  add_cross_streets();
  build_station_index();
  build_roads();
  (this->*recipe(type_).populate)();  // what stands beside the roads
  terrain();
  agents(w);
  w.static_mesh = std::move(mesh_);
  w.stats = stats_;
  return w;
}

}  // namespace world_detail

World generate_world(const WorldOptions& options, uint64_t seed) {
  if (!(options.duration_s >= 0.0)) throw Error("generate_world: negative duration");
  if (!(options.content_radius_m > 0.0 && options.terrain_cell_m > 0.0))
    throw Error("generate_world: content radius and terrain cell must be positive");
  world_detail::WorldBuilder builder(options, seed);
  return builder.build();
}

}  // namespace hdmnet::sim
