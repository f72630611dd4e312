// The classical methods in a method registry (include/hdmnet/registration/method_registry.h), and the ICP refinement
// that turns any registered method into a refined one (hdmnet_icp = hdmnet then ICP).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hdmnet/classical/icp.h"
#include "hdmnet/registration/method_registry.h"

namespace hdmnet {

/// Open3D's process-wide log level set to errors only (its warnings, "too few correspondences" and the like, reach
/// the results as messages instead). For `main` or a module's import (configure_libraries): no call of this library
/// changes it.
void quiet_open3d_logging();

/// identity, icp_p2p, icp_p2pl, fgr, ransac (options read through MethodConfig, see docs/guide/evaluating.md).
void add_classical_methods(MethodRegistry& registry);

/// How the refinement runs: which ICP, at which correspondence distances, on how many points.
struct RefinementOptions {
  enum class Kind {
    kPointToPlane,  ///< coarse-to-fine point-to-plane ICP, one run per distance (target normals computed once)
    kGeneralized,   ///< GICP (icp_generalized) at the first distance
  };
  Kind kind = Kind::kPointToPlane;
  std::vector<double> distances_m = {1.0, 0.5, 0.3};
  /// Random subsamples of the refined input (seeded, 0 = all of it): ICP's cost grows with both, its accuracy
  /// hardly below a few thousand points (docs/experiments.md "The fast refinement preset").
  std::size_t source_points = 0, target_points = 0;
  IcpOptions icp;
};
/// The fast preset (hdmnet_icp_fast, `--refine icp_fast`): the same coarse-to-fine point-to-plane ICP on 2048 source
/// and 8192 target points, stopping when an iteration changes fitness and RMSE by less than 1e-4. Measured by
/// bench_refine (docs/experiments.md "The fast refinement preset"): about 5x faster than the full refinement at the
/// same median error, but from a poor start it converges less often (more pairs left above 0.1 m on simulated
/// validation pairs).
RefinementOptions fast_refinement();

/// "p2pl" / "gicp" <-> Kind; throws Error on other names.
RefinementOptions::Kind parse_refinement_kind(const std::string& name);

/// The refinement alone, from T0: ICP on random subsamples of `source` and `target` (seeds seed + 11 and seed + 12,
/// so that a pair's refinement does not depend on the pairs before it). Invalid when ICP finds no correspondences.
RegistrationResult refine_registration(const PointCloud& source, const PointCloud& target, const Transform& T0,
                                       const RefinementOptions& refinement, uint64_t seed);

/// `base` followed by the refinement started at the base's estimate (refine_registration, seeded by preprocess.seed).
/// Input: `preprocess` (what ICP refines); the base gets a random subsample of it when it takes fewer points (seeds:
/// source preprocess.seed, target + 1, as prepare_pair). When the base fails, its result is returned; when ICP finds
/// no correspondences, the base's estimate is returned with a message saying so. Throws Error when the base
/// voxelises at another size than `preprocess`, or on bad options.
std::unique_ptr<RegistrationMethod> make_refined_method(const std::string& name,
                                                        std::unique_ptr<RegistrationMethod> base,
                                                        const geometry::PreprocessOptions& preprocess,
                                                        const RefinementOptions& refinement);

/// Adds `name`: make_refined_method around the registered method `base`, with the dataset's preprocessing
/// (MethodConfig::preprocess), and `defaults` where the options say nothing. Options: the base's own keys, plus
/// icp_kind (p2pl or gicp), icp_source_points, icp_target_points, icp_max_iterations, icp_relative (convergence:
/// relative change of fitness and RMSE) and icp_normals_radius_m.
void add_refined_method(MethodRegistry& registry, const std::string& name, const std::string& label,
                        const std::string& base, const RefinementOptions& defaults = {});

}  // namespace hdmnet
