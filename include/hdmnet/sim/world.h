// Procedural outdoor worlds: a road with its cross section (lanes, curbs, sidewalks, barriers), the terrain
// around it, the roadside scene of the chosen type, moving agents, and the ego vehicle's drive along the road.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hdmnet/sim/mesh.h"
#include "hdmnet/sim/route.h"

namespace hdmnet::sim {

enum class SceneType : uint8_t {
  kUrban,        ///< street canyons: building facades with setbacks, heights and window recesses; shops, trees
  kResidential,  ///< detached houses, front yards, fences and hedges, driveways, parked cars
  kHighway,      ///< multi-lane carriageways, median barrier, guard rails, sound walls, gantries, fast traffic
  kRural,        ///< narrow road over sloped terrain, vegetation, fields with fences, utility poles, farms
  kTown,         ///< a narrow street of apartment rows behind small front gardens, hedges, street trees, parked cars
};
const char* scene_type_name(SceneType type);
/// "urban", "residential", "highway" or "rural"; throws hdmnet::Error otherwise ("mixed" is the caller's choice
/// of one of these per sequence).
SceneType parse_scene_type(const std::string& name);

struct WorldOptions {
  SceneType type = SceneType::kUrban;
  double duration_s = 20.0;         ///< how long the ego vehicle drives (frames / 10 Hz)
  double margin_m = 160.0;          ///< scenery before the start and after the end of the drive
  double content_radius_m = 140.0;  ///< terrain and objects within this distance of the road
  double terrain_cell_m = 2.0;
  double density_scale = 1.0;   ///< scales the number of roadside objects and agents
  double max_speed_mps = 15.0;  ///< the ego vehicle's speed limit (drives of 0-15 m/s; lower per scene type)
};

enum class AgentKind : uint8_t { kCar, kPedestrian };

/// A moving object that follows the road: a car in a lane or a pedestrian on a sidewalk.
struct Agent {
  AgentKind kind = AgentKind::kCar;
  TriangleMesh mesh;       ///< in the agent frame: x forward, origin on the ground
  double lateral_m = 0.0;  ///< offset from the route centre line (left positive)
  double height_m = 0.0;   ///< above the road surface (sidewalks: the curb height)
  int direction = 1;       ///< +1 along the route, -1 against it
  double s0_m = 0.0;       ///< arc length at t = 0; for a follower, the mean gap ahead of the ego vehicle
  double speed_mps = 0.0;
  double speed_wave_m = 0.0;  ///< amplitude of a slow oscillation of the position (speeding up, falling back)
  double speed_wave_period_s = 10.0;
  double speed_wave_phase_rad = 0.0;
  bool follows_ego = false;  ///< drives in the ego lane at s_ego(t) + s0 + wave (never collides with it)
};
double agent_arc_length(const Agent& agent, double t_s, double s_ego_m);
/// T_world_agent at time t; `s_ego_m` is the ego vehicle's arc length at t (used by followers).
Transform agent_pose(const Agent& agent, const Route& route, double t_s, double s_ego_m);

struct WorldStats {
  std::size_t buildings = 0, houses = 0, trees = 0, bushes = 0, poles = 0, signs = 0, parked_cars = 0,
              cross_streets = 0, moving_cars = 0, pedestrians = 0;
};

struct World {
  SceneType type = SceneType::kUrban;
  Route route;
  Drive drive;  ///< the ego vehicle's s(t) from t = 0
  VehicleMotion ego_motion;
  TriangleMesh static_mesh;
  std::vector<Agent> agents;
  WorldStats stats;
  /// T_world_ego at time t (exact, from the route and the drive).
  Transform ego_pose(double t_s) const;
};

/// Generates a world from `seed` alone (deterministic): the route, the drive, then the scenery along the part of
/// the route the drive covers (plus margins).
World generate_world(const WorldOptions& options, uint64_t seed);

}  // namespace hdmnet::sim
