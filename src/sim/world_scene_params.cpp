// The scene types' parameters and the road cross sections they sweep (src/sim/world_builder.h).
#include <algorithm>
#include <cmath>

#include "world_builder.h"

namespace hdmnet::sim::world_detail {

TypeParams params_for(SceneType type, const SceneRecipe& r, Rng& rng) {
  TypeParams p;
  p.lanes_per_direction = static_cast<int>(r.lanes_per_direction.draw(rng));
  p.lane_w = r.lane_w_m.draw(rng);
  p.parking_w = r.parking_w_m.draw(rng);
  p.curb_h = r.curb_h_m;
  p.sidewalk_w = r.sidewalk_w_m.draw(rng);
  p.verge_w = r.verge_w_m.draw(rng);
  p.median_barrier = r.median_barrier;
  p.verge_material = r.verge_material;
  p.terrain_material = r.terrain_material;
  p.verge_end_h = r.verge_end_h_m;
  p.elevation_amp = r.elevation_amp_m;
  p.elevation_wavelength = r.elevation_wavelength_m;
  p.hills_amp = r.hills_amp_m;
  p.roughness = r.roughness;
  p.blend_w = r.blend_w_m;
  p.speed_limit = r.speed_limit_mps;
  p.stop_probability = r.stop_probability;
  p.crown = r.crown_m;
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

CrossSection cross_section(SceneType type, const TypeParams& p, bool mouth_left, bool mouth_right) {
  CrossSection cs;
  const double R = p.road_half, C = p.corridor_half, V = p.verge_w;
  if (is_street(type)) {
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

void sweep(TriangleMesh& mesh, const Route& route, double s0, double s1, double ds,
           const std::function<CrossSection(double)>& cs_at, double z_offset) {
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

CrossSection strip(double l0, double h0, double l1, double h1, Material m) {
  CrossSection cs;
  cs.add(l0, h0, m);
  cs.add(l1, h1, m);
  return cs;
}

}  // namespace hdmnet::sim::world_detail
