// Placing objects beside the roads without overlap: street furniture, parked cars, buildings, houses, trees.
// (WorldBuilder, src/sim/world_builder.h)
#include <algorithm>
#include <cmath>

#include "hdmnet/core/error.h"
#include "objects.h"
#include "world_builder.h"

namespace hdmnet::sim::world_detail {

Transform WorldBuilder::roadside_frame(const Route& r, double s, int side, double lateral, double along) const {
  const RoutePoint rp = r.at(s);
  const double yaw = rp.heading_rad + (side > 0 ? M_PI : 0.0);
  const Eigen::Vector2d dir(std::cos(yaw), std::sin(yaw));
  const Eigen::Vector2d xy = rp.offset(side * lateral) + along * dir;
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), 0.0);
  return T;
}

void WorldBuilder::place(TriangleMesh local, Transform T, double x0, double x1, double y0, double y1, double sink) {
  double z = std::numeric_limits<double>::infinity();
  for (double x : {x0, x1})
    for (double y : {y0, y1}) z = std::min(z, ground_z((T * Eigen::Vector3d(x, y, 0)).head<2>()));
  T.translation().z() = z - sink;
  local.transform(T);
  mesh_.append(local);
}

bool WorldBuilder::place_small(TriangleMesh local, const Transform& T, double radius, bool check) {
  if (check && !occupancy_.free(T, -radius, radius, -radius, radius)) return false;
  occupancy_.mark(T, -radius, radius, -radius, radius);
  place(std::move(local), T, 0, 0, 0, 0, 0.05);
  return true;
}

bool WorldBuilder::try_footprint(const Transform& T, double x0, double x1, double y0, double y1) {
  const double in = std::min({0.4, 0.25 * (x1 - x0), 0.25 * (y1 - y0)});
  if (!occupancy_.free(T, x0 + in, x1 - in, y0 + in, y1 - in)) return false;
  occupancy_.mark(T, x0 + in, x1 - in, y0 + in, y1 - in);
  return true;
}

void WorldBuilder::street_furniture(double light_spacing, double tree_spacing, double tree_lateral,
                                    double sign_per_km) {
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

void WorldBuilder::parked_cars(double occupancy) {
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

WorldBuilder::Spot WorldBuilder::random_spot(double lat_min, double lat_max) {
  return {rng_.uniform(s_lo_, s_hi_), rng_.uniform01() < 0.5 ? -1 : 1, rng_.uniform(lat_min, lat_max)};
}

void WorldBuilder::scatter_vegetation(double trees_per_km, double bushes_per_km, double lat_min, double lat_max,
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

Transform WorldBuilder::spot_frame(const Spot& sp, double along) const {
  return roadside_frame(*route_, sp.s, sp.side, sp.lateral, along);
}

void WorldBuilder::fill_buildings(double per_km, double lat_min, double lat_max, double height_scale) {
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

void WorldBuilder::fill_houses(double per_km, double lat_min, double lat_max) {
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

void WorldBuilder::tree_lines(double share, double lat_min, double lat_max, double conifer_share) {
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

}  // namespace hdmnet::sim::world_detail
