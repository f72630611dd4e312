#include "hdmnet/sim/mesh.h"

#include <cmath>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

const char* material_name(Material m) {
  static const char* names[] = {"asphalt", "lane_marking", "concrete", "grass",    "gravel",    "facade",
                                "roof",    "glass",        "metal",    "car_body", "car_glass", "tire",
                                "bark",    "leaves",       "wood",     "sign",     "person"};
  static_assert(sizeof(names) / sizeof(names[0]) == static_cast<std::size_t>(Material::kCount));
  return names[static_cast<std::size_t>(m)];
}

bool is_ground_material(Material m) {
  return m == Material::kAsphalt || m == Material::kLaneMarking || m == Material::kConcrete || m == Material::kGrass ||
         m == Material::kGravel;
}

MaterialOptics material_optics(Material m) {
  // NIR albedos of the kind reported for 905 nm LiDAR: asphalt dark, vegetation bright, paint and signs
  // retro-reflective; glass mostly transmits (returns from the interior) or reflects specularly away.
  switch (m) {
    case Material::kAsphalt:
      return {0.12, 0.0, false};
    case Material::kLaneMarking:
      return {0.55, 0.0, true};
    case Material::kConcrete:
      return {0.30, 0.0, false};
    case Material::kGrass:
      return {0.40, 0.0, false};
    case Material::kGravel:
      return {0.25, 0.0, false};
    case Material::kFacade:
      return {0.35, 0.0, false};
    case Material::kRoof:
      return {0.20, 0.0, false};
    case Material::kGlass:
      return {0.08, 0.25, false, 0.5, 5.0};
    case Material::kMetal:
      return {0.35, 0.05, false};
    case Material::kCarBody:
      return {0.30, 0.05, false};
    case Material::kCarGlass:
      return {0.08, 0.3, false, 0.45, 1.5};
    case Material::kTire:
      return {0.05, 0.0, false};
    case Material::kBark:
      return {0.25, 0.0, false};
    case Material::kLeaves:
      return {0.45, 0.0, false};
    case Material::kWood:
      return {0.30, 0.0, false};
    case Material::kSign:
      return {0.90, 0.0, true};
    case Material::kPerson:
      return {0.30, 0.0, false};
    case Material::kCount:
      break;
  }
  throw Error("material_optics: invalid material");
}

void TriangleMesh::append(const TriangleMesh& other) {
  const auto offset = static_cast<uint32_t>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
  albedo_scale.insert(albedo_scale.end(), other.albedo_scale.begin(), other.albedo_scale.end());
}

void TriangleMesh::transform(const Transform& T) {
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  for (auto& v : vertices) v = R * v + t;
}

void TriangleMesh::check_consistent() const {
  if (materials.size() != triangles.size() || albedo_scale.size() != triangles.size())
    throw Error("TriangleMesh: " + std::to_string(triangles.size()) + " triangles but " +
                std::to_string(materials.size()) + " materials and " + std::to_string(albedo_scale.size()) +
                " albedo scales");
  for (const auto& t : triangles)
    for (uint32_t i : t)
      if (i >= vertices.size())
        throw Error("TriangleMesh: vertex index " + std::to_string(i) + " out of range (" +
                    std::to_string(vertices.size()) + " vertices)");
}

uint32_t TriangleMesh::add_vertex(const Eigen::Vector3d& v) {
  vertices.push_back(v.cast<float>());
  return static_cast<uint32_t>(vertices.size() - 1);
}

void TriangleMesh::add_triangle(uint32_t a, uint32_t b, uint32_t c, Material m, float albedo) {
  triangles.push_back({a, b, c});
  materials.push_back(m);
  albedo_scale.push_back(albedo);
}

void TriangleMesh::add_quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                            const Eigen::Vector3d& d, Material m, float albedo) {
  const uint32_t ia = add_vertex(a), ib = add_vertex(b), ic = add_vertex(c), id = add_vertex(d);
  add_triangle(ia, ib, ic, m, albedo);
  add_triangle(ia, ic, id, m, albedo);
}

void TriangleMesh::add_box(const Transform& T, const Eigen::Vector3d& h, Material m, float albedo, bool with_bottom) {
  Eigen::Vector3d c[8];
  for (int i = 0; i < 8; ++i)
    c[i] = T * Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  add_quad(c[0], c[1], c[5], c[4], m, albedo);  // -y
  add_quad(c[2], c[6], c[7], c[3], m, albedo);  // +y
  add_quad(c[0], c[4], c[6], c[2], m, albedo);  // -x
  add_quad(c[1], c[3], c[7], c[5], m, albedo);  // +x
  add_quad(c[4], c[5], c[7], c[6], m, albedo);  // top
  if (with_bottom) add_quad(c[0], c[2], c[3], c[1], m, albedo);
}

void TriangleMesh::add_prism(const Transform& T, const std::vector<Eigen::Vector2d>& fp, double z0, double z1,
                             Material walls, Material top, float albedo) {
  if (fp.size() < 3) throw Error("add_prism: a footprint needs at least 3 corners");
  const std::size_t n = fp.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = fp[i];
    const auto& b = fp[(i + 1) % n];
    add_quad(T * Eigen::Vector3d(a.x(), a.y(), z0), T * Eigen::Vector3d(b.x(), b.y(), z0),
             T * Eigen::Vector3d(b.x(), b.y(), z1), T * Eigen::Vector3d(a.x(), a.y(), z1), walls, albedo);
  }
  const uint32_t first = add_vertex(T * Eigen::Vector3d(fp[0].x(), fp[0].y(), z1));
  uint32_t prev = add_vertex(T * Eigen::Vector3d(fp[1].x(), fp[1].y(), z1));
  for (std::size_t i = 2; i < n; ++i) {
    const uint32_t cur = add_vertex(T * Eigen::Vector3d(fp[i].x(), fp[i].y(), z1));
    add_triangle(first, prev, cur, top, albedo);
    prev = cur;
  }
}

void TriangleMesh::add_cylinder(const Transform& T, const Eigen::Vector3d& base, double r0, double r1, double h,
                                int segments, Material m, float albedo, bool cap_top) {
  if (segments < 3) throw Error("add_cylinder: needs at least 3 segments");
  const uint32_t first = static_cast<uint32_t>(vertices.size());
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * M_PI * i / segments;
    const Eigen::Vector3d dir(std::cos(a), std::sin(a), 0.0);
    add_vertex(T * (base + r0 * dir));
    add_vertex(T * (base + r1 * dir + Eigen::Vector3d(0, 0, h)));
  }
  for (int i = 0; i < segments; ++i) {
    const uint32_t b0 = first + 2 * i, t0 = b0 + 1;
    const uint32_t b1 = first + 2 * ((i + 1) % segments), t1 = b1 + 1;
    add_triangle(b0, b1, t1, m, albedo);
    add_triangle(b0, t1, t0, m, albedo);
  }
  if (cap_top && r1 > 0.0) {
    const uint32_t c = add_vertex(T * (base + Eigen::Vector3d(0, 0, h)));
    for (int i = 0; i < segments; ++i)
      add_triangle(c, first + 2 * i + 1, first + 2 * ((i + 1) % segments) + 1, m, albedo);
  }
}

void TriangleMesh::add_leaf_cloud(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii, int count,
                                  double leaf_size, Material m, Rng& rng, float albedo) {
  for (int k = 0; k < count; ++k) {
    // Uniform in the unit ball by rejection, then scaled to the ellipsoid.
    Eigen::Vector3d u;
    do {
      u = Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    } while (u.squaredNorm() > 1.0);
    const Eigen::Vector3d p = centre + u.cwiseProduct(radii);
    // A random orientation: two orthogonal in-plane axes from a random normal.
    Eigen::Vector3d n(rng.normal(), rng.normal(), rng.normal());
    n.normalize();
    Eigen::Vector3d a = n.unitOrthogonal();
    Eigen::Vector3d b = n.cross(a);
    const double s = leaf_size * rng.uniform(0.6, 1.4);
    const uint32_t i0 = add_vertex(p + s * a);
    const uint32_t i1 = add_vertex(p + s * (-0.5 * a + 0.866 * b));
    const uint32_t i2 = add_vertex(p + s * (-0.5 * a - 0.866 * b));
    add_triangle(i0, i1, i2, m, albedo * static_cast<float>(rng.uniform(0.8, 1.2)));
  }
}

}  // namespace hdmnet::sim
