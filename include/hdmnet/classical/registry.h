// The classical methods in a method registry (include/hdmnet/core/method_registry.h), and the ICP refinement that
// turns any registered method into a refined one (hdmnet_icp = hdmnet then ICP).
#pragma once

#include <memory>
#include <string>

#include "hdmnet/classical/icp.h"
#include "hdmnet/core/method_registry.h"

namespace hdmnet {

/// identity, icp_p2p, icp_p2pl, fgr, ransac (options read through MethodConfig, see docs/baselines.md).
void add_classical_methods(MethodRegistry& registry);

/// `base` followed by coarse-to-fine point-to-plane ICP (1.0 -> 0.5 -> 0.3 m) started at the base's estimate.
/// Input: `preprocess` (what ICP refines); the base gets a random subsample of it when it takes fewer points (seeds:
/// source preprocess.seed, target + 1, as prepare_pair). When the base fails, its result is returned; when ICP finds
/// no correspondences, the base's estimate is returned with a message saying so. Throws Error when the base
/// voxelises at another size than `preprocess`.
std::unique_ptr<RegistrationMethod> make_refined_method(const std::string& name,
                                                        std::unique_ptr<RegistrationMethod> base,
                                                        const PreprocessOptions& preprocess, const IcpOptions& icp);

/// Adds `name`: make_refined_method around the registered method `base`, with the dataset's preprocessing
/// (MethodConfig::preprocess). Options: the base's own keys, plus icp_max_iterations and icp_normals_radius_m.
void add_refined_method(MethodRegistry& registry, const std::string& name, const std::string& label,
                        const std::string& base);

}  // namespace hdmnet
