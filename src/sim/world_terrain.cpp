// The terrain around the roads, and the moving cars and pedestrians. (WorldBuilder, src/sim/world_builder.h)
#include <algorithm>
#include <cmath>

#include "hdmnet/core/error.h"
#include "objects.h"
#include "world_builder.h"

namespace hdmnet::sim::world_detail {

double WorldBuilder::roughness(int64_t ix, int64_t iy) const {
  const uint64_t h =
      splitmix(seed_ ^ splitmix(static_cast<uint64_t>(ix) * 0x9E37ull ^ static_cast<uint64_t>(iy) << 20));
  return p_.roughness * (static_cast<double>(h >> 11) * 0x1.0p-53 * 2.0 - 1.0);
}

void WorldBuilder::terrain() {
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

void WorldBuilder::agents(World& w) {
  const double km = (s_hi_ - s_lo_) / 1000.0;
  const SceneRecipe& r = recipe(type_);
  const double per_lane_km = r.cars_per_lane_km, v_lo = r.car_speed_mps.lo, v_hi = r.car_speed_mps.hi,
               peds_km = r.pedestrians_per_km;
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

}  // namespace hdmnet::sim::world_detail
