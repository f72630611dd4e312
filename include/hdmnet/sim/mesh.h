// Triangle meshes with a material per triangle: what the procedural scenes are built of and the ray caster
// intersects. Builders for the primitives the scenes use (boxes, prisms, cylinders, strips, leaf clouds).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet::sim {

/// Surface classes. They decide the return probability (glass mostly lets the beam through or reflects it away)
/// and whether a point counts as ground.
enum class Material : uint8_t {
  kAsphalt,
  kLaneMarking,
  kConcrete,  ///< sidewalks, curbs, barriers, driveways
  kGrass,     ///< vegetated or bare terrain
  kGravel,
  kFacade,  ///< brick, plaster, stone
  kRoof,
  kGlass,  ///< windows and storefronts
  kMetal,  ///< poles, guard rails, gantries
  kCarBody,
  kCarGlass,
  kTire,
  kBark,
  kLeaves,
  kWood,  ///< fences, posts
  kSign,  ///< retro-reflective sign faces
  kPerson,
  kCount
};
const char* material_name(Material m);
/// True for the surfaces a ground-segmentation would call ground (road, markings, sidewalk, terrain).
bool is_ground_material(Material m);

/// Optical properties at the sensor's wavelength (905 nm).
struct MaterialOptics {
  double reflectivity = 0.3;      ///< diffuse albedo in [0, 1]
  double pass_probability = 0.0;  ///< chance the beam is reflected away or lost without any return (glass)
  bool retro_reflective = false;  ///< returns strongly at any incidence (sign faces, lane paint beads)
  /// Glazing: chance that the beam goes through and returns from what is behind (curtains, furniture, seats),
  /// up to `interior_depth_m` further, which the box-shaped buildings and cars do not model as geometry.
  double interior_probability = 0.0;
  double interior_depth_m = 0.0;
};
MaterialOptics material_optics(Material m);

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<Material> materials;  ///< one per triangle
  std::vector<float> albedo_scale;  ///< one per triangle: per-object variation of the material's reflectivity

  std::size_t num_triangles() const { return triangles.size(); }
  void append(const TriangleMesh& other);
  /// Applies T to every vertex.
  void transform(const Transform& T);
  void check_consistent() const;

  uint32_t add_vertex(const Eigen::Vector3d& v);
  void add_triangle(uint32_t a, uint32_t b, uint32_t c, Material m, float albedo = 1.0f);
  /// A planar quad a-b-c-d (in order around its edge) as two triangles.
  void add_quad(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& d,
                Material m, float albedo = 1.0f);
  /// A box of half extents `half_m` centred at T's origin, axes along T's rotation.
  void add_box(const Transform& T, const Eigen::Vector3d& half_m, Material m, float albedo = 1.0f,
               bool with_bottom = false);
  /// A vertical prism: the convex polygon `footprint` (x, y, counter-clockwise) from z0 to z1, in frame T.
  void add_prism(const Transform& T, const std::vector<Eigen::Vector2d>& footprint, double z0, double z1,
                 Material walls, Material top, float albedo = 1.0f);
  /// A vertical cylinder (or cone frustum) of `segments` sides from base centre `base`, in frame T.
  void add_cylinder(const Transform& T, const Eigen::Vector3d& base, double radius_bottom_m, double radius_top_m,
                    double height_m, int segments, Material m, float albedo = 1.0f, bool cap_top = true);
  /// A porous volume of `count` small randomly oriented triangles ("leaves", `leaf_size_m` across) spread through
  /// the ellipsoid of radii `radii_m` at `centre`: rays partly pass through, as real tree crowns and bushes let
  /// them, giving returns from inside the volume.
  void add_leaf_cloud(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii_m, int count, double leaf_size_m,
                      Material m, Rng& rng, float albedo = 1.0f);
};

}  // namespace hdmnet::sim
