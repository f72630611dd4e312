// Builders of the scene objects, each in its own local frame: origin on the ground at the object's base, x along
// the road (forward), y to the left (towards the road for roadside objects placed on the right), z up.
#pragma once

#include "hdmnet/core/random.h"
#include "hdmnet/sim/mesh.h"

namespace hdmnet::sim::objects {

/// A passenger car (or, with `van`, a taller box-like van) of random size, length along x.
TriangleMesh car(Rng& rng, bool van = false);
/// A pedestrian about 1.6-1.9 m tall.
TriangleMesh pedestrian(Rng& rng);
/// A deciduous (broad crown) or conifer (tall narrow crown) tree: trunk cylinder plus a porous leaf cloud.
TriangleMesh tree(Rng& rng, bool conifer, double scale = 1.0);
/// A bush: a low porous leaf cloud.
TriangleMesh bush(Rng& rng, double scale = 1.0);
/// A hedge of `length_m` along x: overlapping dense leaf clouds.
TriangleMesh hedge(Rng& rng, double length_m, double height_m);
/// A street light: pole, arm over the road (+y) and lamp head.
TriangleMesh street_light(Rng& rng);
/// A wooden utility pole with a cross arm.
TriangleMesh utility_pole(Rng& rng);
/// A traffic sign: post and a plate (square or round) whose face looks along -x, towards traffic moving +x.
TriangleMesh traffic_sign(Rng& rng);
/// A fence along x over `length_m`: posts every `post_spacing_m`, rails or solid panels (`solid`).
TriangleMesh fence(Rng& rng, double length_m, double height_m, double post_spacing_m, bool solid);

/// An urban building: front facade at y = 0 facing +y (the street), extending to y = -depth, x in [0, width].
/// Window recesses in a regular grid (repetitive structure), storefront glazing on the ground floor, optional
/// setback upper floors and balconies.
struct BuildingSpec {
  double width_m = 20, depth_m = 15, height_m = 15;
  double floor_height_m = 3.2;
  double bay_width_m = 3.0;  ///< window + pier
  double window_width_m = 1.4, window_height_m = 1.6;
  double recess_m = 0.2;
  double setback_m = 0.0;  ///< > 0: floors above `setback_floor` are set back by this much
  int setback_floor = 3;
  bool storefront = true;
  bool balconies = false;
  float albedo = 1.0f;
};
BuildingSpec random_building(Rng& rng, double width_m, double max_depth_m);
TriangleMesh building(const BuildingSpec& spec);

/// A detached house with a gable roof: footprint x in [0, width], y in [-depth, 0], front (y = 0) to the street.
TriangleMesh house(Rng& rng, double width_m, double depth_m);
/// A farm building or shed: a large gable-roofed box.
TriangleMesh barn(Rng& rng);
/// A highway sign gantry spanning y in [-span/2, span/2] at x = 0.
TriangleMesh sign_gantry(Rng& rng, double span_m);
/// A bus shelter / kiosk: small glazed box.
TriangleMesh shelter(Rng& rng);

}  // namespace hdmnet::sim::objects
