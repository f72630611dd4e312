// The scene types' recipes: what each puts beside its roads (urban, residential, highway, rural, town). (WorldBuilder,
// src/sim/world_builder.h)
#include <algorithm>
#include <array>
#include <cmath>

#include "hdmnet/core/error.h"
#include "objects.h"
#include "world_builder.h"

namespace hdmnet::sim::world_detail {

const SceneRecipe& WorldBuilder::recipe(SceneType type) {
  static const std::array<SceneRecipe, 5> recipes = [] {
    std::array<SceneRecipe, 5> t;
    SceneRecipe& u = t[static_cast<int>(SceneType::kUrban)];
    u.lanes_per_direction = {0.5, 1, 2};
    u.lane_w_m = {3.25, 3.25};
    u.parking_w_m = {0.7, 2.2, 0.0};
    u.curb_h_m = 0.15;
    u.sidewalk_w_m = {3.0, 5.5};
    u.verge_material = u.terrain_material = Material::kConcrete;
    u.elevation_amp_m = 0.8, u.elevation_wavelength_m = 700, u.hills_amp_m = 0.2, u.roughness = 0.01;
    u.speed_limit_mps = 14.0, u.stop_probability = 0.15;
    u.straight_m = {60, 200}, u.corner_p = 0.65, u.corner_radius_m = {18, 26};
    u.bend_deg = {8, 20}, u.bend_radius_m = {80, 200};
    u.cars_per_lane_km = 8, u.car_speed_mps = {5, 13}, u.pedestrians_per_km = 40;
    u.populate = &WorldBuilder::urban;

    SceneRecipe& r = t[static_cast<int>(SceneType::kResidential)];
    r.lanes_per_direction = {1, 1, 1};
    r.lane_w_m = {3.2, 3.2};
    r.parking_w_m = {0.5, 2.0, 0.0};
    r.curb_h_m = 0.12;
    r.sidewalk_w_m = {1.5, 2.5};
    r.verge_material = r.terrain_material = Material::kGrass;
    r.elevation_amp_m = 2.0, r.elevation_wavelength_m = 500, r.hills_amp_m = 0.8, r.roughness = 0.04;
    r.speed_limit_mps = 11.0, r.stop_probability = 0.1;
    r.straight_m = {40, 150}, r.corner_p = 0.55, r.corner_radius_m = {14, 22};
    r.bend_deg = {15, 40}, r.bend_radius_m = {40, 120};
    r.cars_per_lane_km = 3, r.car_speed_mps = {4, 11}, r.pedestrians_per_km = 10;
    r.populate = &WorldBuilder::residential;

    SceneRecipe& h = t[static_cast<int>(SceneType::kHighway)];
    h.lanes_per_direction = {0.5, 2, 3};
    h.lane_w_m = {3.75, 3.75};
    h.parking_w_m = {1, 0.0, 0.0};
    h.median_barrier = true;
    h.verge_material = h.terrain_material = Material::kGrass;
    h.verge_end_h_m = -0.3;
    h.elevation_amp_m = 4.0, h.elevation_wavelength_m = 1500, h.hills_amp_m = 5.0, h.roughness = 0.05;
    h.blend_w_m = 25.0, h.speed_limit_mps = 15.0, h.stop_probability = 0.02, h.crown_m = 0.3;
    h.straight_m = {200, 800}, h.corner_p = 0;  // no corners: long straights and wide curves
    h.bend_deg = {5, 20}, h.bend_radius_m = {600, 1500};
    h.cars_per_lane_km = 8, h.car_speed_mps = {18, 32}, h.pedestrians_per_km = 0;
    h.populate = &WorldBuilder::highway;

    SceneRecipe& l = t[static_cast<int>(SceneType::kRural)];
    l.lanes_per_direction = {1, 1, 1};
    l.lane_w_m = {2.8, 3.2};
    l.parking_w_m = {1, 0.0, 0.0};
    l.verge_material = l.terrain_material = Material::kGrass;
    l.verge_end_h_m = -0.15;
    l.elevation_amp_m = 6.0, l.elevation_wavelength_m = 500, l.hills_amp_m = 6.0, l.roughness = 0.08;
    l.blend_w_m = 20.0, l.speed_limit_mps = 15.0, l.stop_probability = 0.05;
    l.straight_m = {20, 150}, l.corner_p = 0;  // winding: every straight ends in a curve
    l.bend_deg = {10, 60}, l.bend_radius_m = {60, 300};
    l.cars_per_lane_km = 2, l.car_speed_mps = {9, 22}, l.pedestrians_per_km = 1;
    l.populate = &WorldBuilder::rural;

    // A residential street of the older towns (KITTI's Karlsruhe): one lane each way between cars parked along
    // both curbs, a narrow sidewalk, and a garden strip before the apartment rows. Chosen to match real KITTI
    // scans' statistics (docs/design/realism.md): the walls at 6-12 m beside the road that hold most of the
    // points above the ground.
    SceneRecipe& w = t[static_cast<int>(SceneType::kTown)];
    w.lanes_per_direction = {1, 1, 1};
    w.lane_w_m = {3.0, 3.3};
    w.parking_w_m = {0.75, 2.0, 0.0};
    w.curb_h_m = 0.12;
    w.sidewalk_w_m = {1.5, 2.5};
    w.verge_w_m = {0.3, 1.2};
    w.verge_material = w.terrain_material = Material::kGrass;
    w.elevation_amp_m = 1.0, w.elevation_wavelength_m = 600, w.hills_amp_m = 0.4, w.roughness = 0.03;
    w.speed_limit_mps = 10.0, w.stop_probability = 0.1;
    w.straight_m = {60, 200}, w.corner_p = 0.5, w.corner_radius_m = {14, 22};
    w.bend_deg = {10, 30}, w.bend_radius_m = {60, 150};
    w.cars_per_lane_km = 4, w.car_speed_mps = {4, 10}, w.pedestrians_per_km = 20;
    w.populate = &WorldBuilder::town;
    return t;
  }();
  return recipes.at(static_cast<std::size_t>(type));
}

void WorldBuilder::urban() {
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
        courtyard(s, W, side, front, 4, {3.0, 8.0}, {2.0, 10.0});  // or a parking lot
      } else {
        green(s, W, side, front, 4, {1.0, 20.0}, {0.5, 6.0});  // a small park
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

void WorldBuilder::residential() {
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

void WorldBuilder::courtyard(double s, double W, int side, double front, int max_cars, Span car_lateral,
                             Span tree_lateral) {
  const int cars = static_cast<int>(rng_.uniform_index(static_cast<uint64_t>(max_cars)));
  for (int c = 0; c < cars; ++c) {
    Transform T = roadside_frame(*route_, s + 2.5 + c * 3.0, side, front + car_lateral.draw(rng_));
    T.linear() = T.linear() * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    if (try_footprint(T, -2.5, 2.5, -1.0, 1.0)) {
      place(objects::car(rng_), T, 0, 0, 0, 0, 0.0);
      ++stats_.parked_cars;
    }
  }
  const auto T = roadside_frame(*route_, s + W / 2, side, front + tree_lateral.draw(rng_));
  if (place_small(objects::tree(rng_, false), T, 0.8)) ++stats_.trees;
}

void WorldBuilder::green(double s, double W, int side, double front, int trees, Span tree_lateral, Span bush_lateral) {
  for (int k = 0; k < trees; ++k) {
    const auto T = roadside_frame(*route_, s + rng_.uniform(0, W), side, front + tree_lateral.draw(rng_));
    if (place_small(objects::tree(rng_, false), T, 0.8)) ++stats_.trees;
    const auto Tb = roadside_frame(*route_, s + rng_.uniform(0, W), side, front + bush_lateral.draw(rng_));
    if (place_small(objects::bush(rng_), Tb, 0.6)) ++stats_.bushes;
  }
}

void WorldBuilder::town() {
  const double front = p_.corridor_half + p_.verge_w;
  for (int side : {-1, 1}) {
    double s = s_lo_;
    while (s < s_hi_) {
      const double W = rng_.uniform(14.0, 32.0), u = rng_.uniform01();
      if (u < 0.85) {
        // An apartment row of 3-5 floors behind a front garden, fenced or hedged along the sidewalk.
        const double setback = rng_.uniform(1.0, 3.5);
        objects::BuildingSpec b = objects::random_building(rng_, W - rng_.uniform(0.0, 0.5), 16.0);
        b.height_m = (3 + static_cast<int>(rng_.uniform_index(3))) * b.floor_height_m + rng_.uniform(0.5, 2.5);
        b.storefront = rng_.uniform01() < 0.1;
        b.setback_m = 0.0;
        const Transform T = roadside_frame(*route_, s + W / 2, side, front + setback, -W / 2);
        if (try_footprint(T, 0.0, b.width_m, -b.depth_m, 0.0)) {
          place(objects::building(b), T, 0.0, b.width_m, -b.depth_m, 0.0);
          ++stats_.buildings;
          front_garden(T, b.width_m, setback);
        }
      } else if (u < 0.95) {
        courtyard(s, W, side, front, 3, {4.0, 10.0}, {3.0, 12.0});  // a gateway to the courtyard behind
      } else {
        green(s, W, side, front, 3, {2.0, 15.0}, {0.5, 5.0});
      }
      s += W + (rng_.uniform01() < 0.7 ? rng_.uniform(0.0, 1.0) : rng_.uniform(3.0, 8.0));
    }
  }
  street_furniture(rng_.uniform(25.0, 35.0), rng_.uniform(12.0, 20.0), p_.road_half + 0.5, 5.0);
  parked_cars(0.6);
  fill_buildings(100.0, front + 22.0, o_.content_radius_m - 10.0, 1.0);
  scatter_vegetation(30.0, 30.0, front + 8.0, 80.0, 0.15, false);
}

void WorldBuilder::front_garden(const Transform& T, double W, double setback) {
  // The boundary along the sidewalk: a hedge, a fence or open, with a gate of 1.2-2 m.
  const double u = rng_.uniform01(), yf = setback - 0.4;
  const double gate = rng_.uniform(0.5, W - 2.5), gate_w = rng_.uniform(1.2, 2.0);
  auto boundary = [&](double x0, double x1) {
    if (x1 - x0 < 1.0) return;
    const Transform Tf = T * Eigen::Translation3d(x0, yf, 0.0);
    if (u < 0.5) {
      place(objects::hedge(rng_, x1 - x0, rng_.uniform(0.8, 1.8)), Tf, 0, x1 - x0, 0, 0, 0.05);
      ++stats_.bushes;
    } else if (u < 0.8) {
      place(objects::fence(rng_, x1 - x0, rng_.uniform(0.8, 1.5), 2.0, rng_.uniform01() < 0.5), Tf, 0, x1 - x0, 0, 0,
            0.05);
    }
  };
  boundary(0.0, gate);
  boundary(gate + gate_w, W);
  const int n_bushes = static_cast<int>(rng_.uniform_index(4));
  for (int k = 0; k < n_bushes; ++k) {
    const Transform Tb =
        T * Eigen::Translation3d(rng_.uniform(0.5, W - 0.5), rng_.uniform(0.6, std::max(0.7, yf - 0.5)), 0.0);
    if (place_small(objects::bush(rng_, rng_.uniform(0.5, 1.1)), Tb, 0.4)) ++stats_.bushes;
  }
  if (setback > 2.5 && rng_.uniform01() < 0.4) {
    const Transform Tt = T * Eigen::Translation3d(rng_.uniform(1.0, W - 1.0), setback * 0.5, 0.0);
    if (place_small(objects::tree(rng_, false, rng_.uniform(0.6, 1.0)), Tt, 0.6)) ++stats_.trees;
  }
}

void WorldBuilder::lot_details(const Transform& T, double W, double setback, double xh, double Wh, double Dh) {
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
    Transform Tc =
        T * Eigen::Translation3d(xd + 1.5, setback * 0.5, 0.0) * Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ());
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
        T * Eigen::Translation3d(rng_.uniform(0.5, W - 0.5),
                                 back ? -Dh - rng_.uniform(3.0, 12.0) : rng_.uniform(1.5, std::max(1.6, setback - 1.5)),
                                 0.0);
    if (place_small(objects::tree(rng_, rng_.uniform01() < 0.2, rng_.uniform(0.7, 1.2)), Tt, 0.6)) ++stats_.trees;
  }
}

void WorldBuilder::highway() {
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

void WorldBuilder::rural() {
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
          if (try_footprint(T, 0, 8, -0.2, 0.2)) place(objects::fence(rng_, 8.0, 1.2, 2.7, false), T, 0, 8, 0, 0, 0.05);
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

}  // namespace hdmnet::sim::world_detail
