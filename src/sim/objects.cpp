#include "objects.h"

#include <algorithm>
#include <cmath>

namespace hdmnet::sim::objects {

namespace {

Transform frame(double x, double y, double z, double yaw = 0.0) {
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// A frame whose local z axis points along world -y and local y along world +z: prisms built in it extrude a
// side profile drawn in (x, z) across the width of a vehicle.
Transform side_profile_frame() {
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T;
}

float jitter(Rng& rng, double spread) { return static_cast<float>(rng.uniform(1.0 - spread, 1.0 + spread)); }

void box_between(TriangleMesh& m, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Material mat, float albedo) {
  m.add_box(frame(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()), 0.5 * (lo.z() + hi.z())), 0.5 * (hi - lo), mat,
            albedo);
}

// A vertical wall quad in the plane y = y0 over x in [x0, x1], z in [z0, z1].
void wall_xz(TriangleMesh& m, double y0, double x0, double x1, double z0, double z1, Material mat, float albedo) {
  if (x1 - x0 <= 1e-6 || z1 - z0 <= 1e-6) return;
  m.add_quad({x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}, mat, albedo);
}

// A facade in the plane y = y0 (facing +y) over x in [0, width], z in [z_base, z_top], with window recesses.
void windowed_facade(TriangleMesh& m, const BuildingSpec& b, double y0, double z_base, double z_top, int first_floor,
                     bool storefront) {
  const float alb = b.albedo;
  const int bays = std::max(1, static_cast<int>(b.width_m / b.bay_width_m));
  const double bay = b.width_m / bays;
  const double ww = std::min(b.window_width_m, 0.8 * bay);
  int floor = first_floor;
  for (double z0 = z_base; z0 < z_top - 1e-6; z0 += b.floor_height_m, ++floor) {
    const double z1 = std::min(z_top, z0 + b.floor_height_m);
    const bool shop = storefront && floor == 0;
    const double zw0 = shop ? z0 + 0.4 : z0 + 0.9;
    const double zw1 = shop ? std::min(z1 - 0.4, z0 + 3.0) : std::min(z1 - 0.3, zw0 + b.window_height_m);
    const double wwf = shop ? 0.85 * bay : ww;
    const double depth = shop ? 0.1 : b.recess_m;
    if (zw1 <= zw0 + 0.2) {
      wall_xz(m, y0, 0.0, b.width_m, z0, z1, Material::kFacade, alb);
      continue;
    }
    wall_xz(m, y0, 0.0, b.width_m, z0, zw0, Material::kFacade, alb);
    wall_xz(m, y0, 0.0, b.width_m, zw1, z1, Material::kFacade, alb);
    double x_prev = 0.0;
    for (int k = 0; k < bays; ++k) {
      const double xc = (k + 0.5) * bay;
      const double xw0 = xc - 0.5 * wwf, xw1 = xc + 0.5 * wwf;
      wall_xz(m, y0, x_prev, xw0, zw0, zw1, Material::kFacade, alb);  // pier
      x_prev = xw1;
      const double yg = y0 - depth;
      wall_xz(m, yg, xw0, xw1, zw0, zw1, Material::kGlass, 1.0f);
      // Reveals: the four faces of the recess.
      m.add_quad({xw0, y0, zw0}, {xw1, y0, zw0}, {xw1, yg, zw0}, {xw0, yg, zw0}, Material::kFacade, alb);
      m.add_quad({xw0, y0, zw1}, {xw0, yg, zw1}, {xw1, yg, zw1}, {xw1, y0, zw1}, Material::kFacade, alb);
      m.add_quad({xw0, y0, zw0}, {xw0, yg, zw0}, {xw0, yg, zw1}, {xw0, y0, zw1}, Material::kFacade, alb);
      m.add_quad({xw1, y0, zw0}, {xw1, y0, zw1}, {xw1, yg, zw1}, {xw1, yg, zw0}, Material::kFacade, alb);
    }
    wall_xz(m, y0, x_prev, b.width_m, zw0, zw1, Material::kFacade, alb);
    if (b.balconies && floor >= 1) {
      for (int k = 0; k < bays; ++k) {
        const double xc = (k + 0.5) * bay;
        box_between(m, {xc - 0.45 * bay, y0, z0 - 0.15}, {xc + 0.45 * bay, y0 + 1.1, z0}, Material::kConcrete, alb);
        box_between(m, {xc - 0.45 * bay, y0 + 1.05, z0}, {xc + 0.45 * bay, y0 + 1.1, z0 + 1.0}, Material::kMetal, 1.0f);
      }
    }
  }
}

}  // namespace

TriangleMesh car(Rng& rng, bool van) {
  TriangleMesh m;
  const double L = van ? rng.uniform(4.8, 5.6) : rng.uniform(3.9, 4.9);
  const double W = van ? rng.uniform(1.9, 2.05) : rng.uniform(1.7, 1.9);
  const double H = van ? rng.uniform(1.9, 2.4) : rng.uniform(1.38, 1.6);
  const float alb = static_cast<float>(rng.uniform(0.4, 2.2));  // paint colours differ widely in the NIR
  const Transform S = side_profile_frame();
  const double h = L / 2;
  if (van) {
    m.add_prism(S, {{-h, 0.3}, {h, 0.3}, {h, 1.0}, {h - 0.6, 1.25}, {h - 0.6, H}, {-h, H}}, -W / 2, W / 2,
                Material::kCarBody, Material::kCarBody, alb);
    m.add_quad({h - 0.02, -W / 2 + 0.1, 1.05}, {h - 0.58, -W / 2 + 0.1, 1.25 + 0.0}, {h - 0.58, W / 2 - 0.1, 1.25},
               {h - 0.02, W / 2 - 0.1, 1.05}, Material::kCarGlass);
  } else {
    const double hood = rng.uniform(0.75, 0.9), belt = hood + 0.1;
    m.add_prism(
        S, {{-h, 0.3}, {h, 0.3}, {h, 0.65}, {h - 0.25, hood}, {h - 1.2, belt}, {-h + 0.35, belt + 0.03}, {-h, hood}},
        -W / 2, W / 2, Material::kCarBody, Material::kCarBody, alb);
    const double wf = h - 1.2, rf = h - 2.0, rr = -h + 0.9, wr = -h + 0.35;
    m.add_prism(S, {{wf, belt}, {rf, H}, {rr, H}, {wr, belt + 0.03}}, -(W / 2 - 0.1), W / 2 - 0.1, Material::kCarGlass,
                Material::kCarGlass, 1.0f);
    box_between(m, {rr, -(W / 2 - 0.12), H}, {rf, W / 2 - 0.12, H + 0.03}, Material::kCarBody, alb);
  }
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1) ? h - 0.8 : -h + 0.75;
    const double y = (i & 2) ? W / 2 - 0.12 : -W / 2 + 0.12;
    Transform T = side_profile_frame();
    T.translation() = Eigen::Vector3d(x, y, 0.0);
    m.add_cylinder(T, {0.0, 0.31, -0.11}, 0.31, 0.31, 0.22, 8, Material::kTire);
  }
  return m;
}

TriangleMesh pedestrian(Rng& rng) {
  TriangleMesh m;
  const double s = rng.uniform(0.9, 1.08);
  const float alb = jitter(rng, 0.5);
  const double stride = rng.uniform(-0.15, 0.15);
  box_between(m, {-0.06 + stride, 0.03, 0.0}, {0.08 + stride, 0.17, 0.85 * s}, Material::kPerson, alb);
  box_between(m, {-0.06 - stride, -0.17, 0.0}, {0.08 - stride, -0.03, 0.85 * s}, Material::kPerson, alb);
  box_between(m, {-0.12, -0.21, 0.85 * s}, {0.12, 0.21, 1.45 * s}, Material::kPerson, alb);
  box_between(m, {-0.05, 0.21, 0.8 * s}, {0.07, 0.29, 1.42 * s}, Material::kPerson, alb);
  box_between(m, {-0.05, -0.29, 0.8 * s}, {0.07, -0.21, 1.42 * s}, Material::kPerson, alb);
  m.add_cylinder(Transform::Identity(), {0.0, 0.0, 1.47 * s}, 0.1, 0.1, 0.24 * s, 6, Material::kPerson, alb);
  return m;
}

TriangleMesh tree(Rng& rng, bool conifer, double scale) {
  TriangleMesh m;
  const float alb = jitter(rng, 0.2);
  if (conifer) {
    const double H = scale * rng.uniform(7.0, 16.0);
    const double r = scale * rng.uniform(1.2, 2.4);
    m.add_cylinder(Transform::Identity(), {0, 0, 0}, 0.18 * scale, 0.08 * scale, 0.9 * H, 6, Material::kBark);
    const Eigen::Vector3d radii(r, r, 0.38 * H);
    const double volume = 4.0 / 3.0 * M_PI * radii.prod();
    m.add_leaf_cloud({0, 0, 0.58 * H}, radii, static_cast<int>(std::clamp(8.0 * volume, 80.0, 2500.0)), 0.28,
                     Material::kLeaves, rng, alb);
    return m;
  }
  const double trunk_h = scale * rng.uniform(1.8, 3.5);
  const double r_xy = scale * rng.uniform(1.6, 3.6), r_z = scale * rng.uniform(1.4, 3.0);
  const double trunk_r = scale * rng.uniform(0.12, 0.3);
  m.add_cylinder(Transform::Identity(), {0, 0, 0}, trunk_r, 0.7 * trunk_r, trunk_h + 0.6 * r_z, 7, Material::kBark);
  // A few main branches from the top of the trunk into the crown.
  for (int b = 0; b < 4; ++b) {
    const double a = rng.uniform(0, 2 * M_PI);
    Transform T = Transform::Identity();
    T.linear() = (Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(0, 0, trunk_h);
    m.add_cylinder(T, {0, 0, 0}, 0.5 * trunk_r, 0.2 * trunk_r, 0.8 * r_xy, 5, Material::kBark, 1.0f, false);
  }
  const Eigen::Vector3d radii(r_xy * rng.uniform(0.85, 1.15), r_xy * rng.uniform(0.85, 1.15), r_z);
  const double volume = 4.0 / 3.0 * M_PI * radii.prod();
  m.add_leaf_cloud({0, 0, trunk_h + r_z * 0.9}, radii, static_cast<int>(std::clamp(6.0 * volume, 100.0, 3000.0)), 0.3,
                   Material::kLeaves, rng, alb);
  return m;
}

TriangleMesh bush(Rng& rng, double scale) {
  TriangleMesh m;
  const Eigen::Vector3d radii(scale * rng.uniform(0.5, 1.4), scale * rng.uniform(0.5, 1.4),
                              scale * rng.uniform(0.4, 0.9));
  const double volume = 4.0 / 3.0 * M_PI * radii.prod();
  m.add_leaf_cloud({0, 0, radii.z() * 0.9}, radii, static_cast<int>(std::clamp(30.0 * volume, 20.0, 600.0)), 0.16,
                   Material::kLeaves, rng, jitter(rng, 0.2));
  return m;
}

TriangleMesh hedge(Rng& rng, double length, double height) {
  TriangleMesh m;
  const float alb = jitter(rng, 0.15);
  for (double x = 0.4; x < length; x += 0.8) {
    const Eigen::Vector3d radii(0.6, 0.45, 0.5 * height);
    m.add_leaf_cloud({x, 0, 0.5 * height}, radii, 40, 0.15, Material::kLeaves, rng, alb);
  }
  return m;
}

TriangleMesh street_light(Rng& rng) {
  TriangleMesh m;
  const double H = rng.uniform(6.5, 9.5), arm = rng.uniform(1.2, 2.6);
  m.add_cylinder(Transform::Identity(), {0, 0, 0}, 0.13, 0.07, H, 8, Material::kMetal);
  box_between(m, {-0.04, 0.0, H - 0.08}, {0.04, arm, H}, Material::kMetal, 1.0f);
  box_between(m, {-0.15, arm - 0.1, H - 0.2}, {0.15, arm + 0.5, H - 0.02}, Material::kMetal, 1.0f);
  return m;
}

TriangleMesh utility_pole(Rng& rng) {
  TriangleMesh m;
  const double H = rng.uniform(8.0, 11.0);
  m.add_cylinder(Transform::Identity(), {0, 0, 0}, 0.16, 0.12, H, 7, Material::kWood);
  box_between(m, {-1.1, -0.06, H - 0.7}, {1.1, 0.06, H - 0.55}, Material::kWood, 1.0f);
  return m;
}

TriangleMesh traffic_sign(Rng& rng) {
  TriangleMesh m;
  const double H = rng.uniform(2.0, 2.8);
  m.add_cylinder(Transform::Identity(), {0, 0, 0}, 0.035, 0.035, H + 0.3, 6, Material::kMetal);
  const double s = rng.uniform(0.3, 0.45);
  if (rng.uniform01() < 0.5) {
    box_between(m, {-0.04, -s, H - s}, {-0.02, s, H + s}, Material::kSign, 1.0f);
  } else {
    Transform T = Transform::Identity();
    T.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(-0.02, 0, H);
    m.add_cylinder(T, {0, 0, 0}, s, s, 0.02, 8, Material::kSign);
  }
  return m;
}

TriangleMesh fence(Rng& rng, double length, double height, double spacing, bool solid) {
  TriangleMesh m;
  const float alb = jitter(rng, 0.3);
  for (double x = 0.0; x <= length + 1e-6; x += spacing)
    box_between(m, {x - 0.05, -0.05, 0.0}, {x + 0.05, 0.05, height + 0.05}, Material::kWood, alb);
  if (solid) {
    box_between(m, {0.0, -0.015, 0.05}, {length, 0.015, height}, Material::kWood, alb);
  } else {
    for (double zr : {0.35 * height, 0.85 * height})
      box_between(m, {0.0, -0.02, zr - 0.05}, {length, 0.02, zr + 0.05}, Material::kWood, alb);
  }
  return m;
}

BuildingSpec random_building(Rng& rng, double width, double max_depth) {
  BuildingSpec b;
  b.width_m = width;
  b.depth_m = std::min(max_depth, rng.uniform(10.0, 22.0));
  b.floor_height_m = rng.uniform(2.9, 3.6);
  const int floors = 2 + static_cast<int>(rng.uniform_index(9));
  b.height_m = floors * b.floor_height_m + rng.uniform(0.0, 1.2);
  b.bay_width_m = rng.uniform(2.2, 4.0);
  b.window_width_m = rng.uniform(0.9, 0.75 * b.bay_width_m);
  b.window_height_m = rng.uniform(1.2, 1.9);
  b.recess_m = rng.uniform(0.08, 0.35);
  b.storefront = rng.uniform01() < 0.55;
  b.balconies = rng.uniform01() < 0.25;
  if (floors >= 5 && rng.uniform01() < 0.3) {
    b.setback_m = rng.uniform(1.5, 4.0);
    b.setback_floor = 2 + static_cast<int>(rng.uniform_index(static_cast<uint64_t>(floors - 3)));
  }
  b.albedo = jitter(rng, 0.45);
  return b;
}

TriangleMesh building(const BuildingSpec& b) {
  TriangleMesh m;
  const float alb = b.albedo;
  const double W = b.width_m, D = b.depth_m, H = b.height_m;
  const double z_set = b.setback_m > 0 ? b.setback_floor * b.floor_height_m : H;
  // Front facade (podium or whole height), with windows.
  windowed_facade(m, b, 0.0, 0.0, z_set, 0, b.storefront);
  // Back and side walls: plain.
  m.add_quad({0, -D, 0}, {0, -D, H}, {W, -D, H}, {W, -D, 0}, Material::kFacade, alb);
  const double yf_top = b.setback_m > 0 ? -b.setback_m : 0.0;
  for (double x : {0.0, W}) {
    m.add_quad({x, 0, 0}, {x, -D, 0}, {x, -D, z_set}, {x, 0, z_set}, Material::kFacade, alb);
    if (z_set < H) m.add_quad({x, yf_top, z_set}, {x, -D, z_set}, {x, -D, H}, {x, yf_top, H}, Material::kFacade, alb);
  }
  if (z_set < H) {
    BuildingSpec upper = b;
    upper.storefront = false;
    windowed_facade(m, upper, yf_top, z_set, H, b.setback_floor, false);
    m.add_quad({0, 0, z_set}, {W, 0, z_set}, {W, yf_top, z_set}, {0, yf_top, z_set}, Material::kRoof, 1.0f);
  }
  m.add_quad({0, yf_top, H}, {W, yf_top, H}, {W, -D, H}, {0, -D, H}, Material::kRoof, 1.0f);
  // A parapet along the roof edge.
  box_between(m, {0, yf_top - 0.25, H}, {W, yf_top, H + 0.6}, Material::kFacade, alb);
  return m;
}

TriangleMesh house(Rng& rng, double W, double D) {
  TriangleMesh m;
  const float alb = jitter(rng, 0.4);
  const double wall_h = rng.uniform(2.7, 5.6), roof_h = rng.uniform(1.5, 3.5), over = 0.4;
  // Walls.
  m.add_quad({0, 0, 0}, {W, 0, 0}, {W, 0, wall_h}, {0, 0, wall_h}, Material::kFacade, alb);
  m.add_quad({0, -D, 0}, {0, -D, wall_h}, {W, -D, wall_h}, {W, -D, 0}, Material::kFacade, alb);
  m.add_quad({0, 0, 0}, {0, 0, wall_h}, {0, -D, wall_h}, {0, -D, 0}, Material::kFacade, alb);
  m.add_quad({W, 0, 0}, {W, -D, 0}, {W, -D, wall_h}, {W, 0, wall_h}, Material::kFacade, alb);
  // Gable roof with the ridge parallel to the street.
  const double ym = -D / 2;
  const Eigen::Vector3d r0(-over, ym, wall_h + roof_h), r1(W + over, ym, wall_h + roof_h);
  m.add_quad({-over, over, wall_h - 0.25}, {W + over, over, wall_h - 0.25}, r1, r0, Material::kRoof, 1.0f);
  m.add_quad({-over, -D - over, wall_h - 0.25}, r0, r1, {W + over, -D - over, wall_h - 0.25}, Material::kRoof, 1.0f);
  for (double x : {0.0, W}) {
    const uint32_t a = m.add_vertex({x, 0, wall_h}), b = m.add_vertex({x, -D, wall_h}),
                   c = m.add_vertex({x, ym, wall_h + roof_h});
    m.add_triangle(a, b, c, Material::kFacade, alb);
  }
  // Windows slightly proud of the front wall and a door.
  const int n = std::max(1, static_cast<int>(W / 3.0));
  for (int k = 0; k < n; ++k) {
    const double xc = (k + 0.5) * W / n;
    const bool door = k == n / 2 && rng.uniform01() < 0.7;
    const double z0 = door ? 0.0 : 0.9, z1 = door ? 2.1 : 2.2;
    m.add_quad({xc - 0.6, 0.03, z0}, {xc + 0.6, 0.03, z0}, {xc + 0.6, 0.03, z1}, {xc - 0.6, 0.03, z1},
               door ? Material::kWood : Material::kGlass, 1.0f);
    if (wall_h > 4.5 && !door)
      m.add_quad({xc - 0.5, 0.03, 3.3}, {xc + 0.5, 0.03, 3.3}, {xc + 0.5, 0.03, 4.4}, {xc - 0.5, 0.03, 4.4},
                 Material::kGlass, 1.0f);
  }
  return m;
}

TriangleMesh barn(Rng& rng) {
  TriangleMesh m;
  const double W = rng.uniform(12, 28), D = rng.uniform(8, 14), Hw = rng.uniform(4, 7), Hr = rng.uniform(2, 4);
  const Material wall = rng.uniform01() < 0.5 ? Material::kWood : Material::kMetal;
  m.add_prism(Transform::Identity(), {{0, -D}, {W, -D}, {W, 0}, {0, 0}}, 0.0, Hw, wall, Material::kRoof);
  const Eigen::Vector3d a(-0.3, 0.3, Hw - 0.1), b(W + 0.3, 0.3, Hw - 0.1), c(W + 0.3, -D / 2, Hw + Hr),
      d(-0.3, -D / 2, Hw + Hr), e(W + 0.3, -D - 0.3, Hw - 0.1), f(-0.3, -D - 0.3, Hw - 0.1);
  m.add_quad(a, b, c, d, Material::kRoof);
  m.add_quad(d, c, e, f, Material::kRoof);
  for (double x : {0.0, W}) {
    const uint32_t i0 = m.add_vertex({x, 0, Hw}), i1 = m.add_vertex({x, -D, Hw}),
                   i2 = m.add_vertex({x, -D / 2, Hw + Hr});
    m.add_triangle(i0, i1, i2, wall);
  }
  return m;
}

TriangleMesh sign_gantry(Rng& rng, double span) {
  TriangleMesh m;
  const double H = rng.uniform(5.5, 6.5);
  for (double y : {-span / 2, span / 2})
    box_between(m, {-0.2, y - 0.2, 0}, {0.2, y + 0.2, H + 1.2}, Material::kMetal, 1.0f);
  box_between(m, {-0.3, -span / 2, H + 0.7}, {0.3, span / 2, H + 1.2}, Material::kMetal, 1.0f);
  const int plates = 1 + static_cast<int>(rng.uniform_index(3));
  for (int p = 0; p < plates; ++p) {
    const double yc = -span / 2 + (p + 0.5) * span / plates;
    box_between(m, {-0.45, yc - 1.6, H}, {-0.35, yc + 1.6, H + 1.9}, Material::kSign, 1.0f);
  }
  return m;
}

TriangleMesh shelter(Rng& rng) {
  TriangleMesh m;
  const double L = rng.uniform(2.5, 4.0);
  m.add_prism(Transform::Identity(), {{0, -1.4}, {L, -1.4}, {L, 0}, {0, 0}}, 0.0, 2.4, Material::kGlass,
              Material::kMetal);
  for (double x : {0.05, L - 0.05})
    for (double y : {-1.35, -0.05})
      box_between(m, {x - 0.04, y - 0.04, 0}, {x + 0.04, y + 0.04, 2.45}, Material::kMetal, 1.0f);
  box_between(m, {-0.1, -1.5, 2.4}, {L + 0.1, 0.1, 2.5}, Material::kMetal, 1.0f);
  return m;
}

}  // namespace hdmnet::sim::objects
