// Every registration method of this build in one registry: the layer above the method libraries, for front ends
// (the CLI, the Python module) and for programs that want methods by name.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "hdmnet/registration/method_registry.h"

namespace hdmnet {

/// The classical methods (identity, icp_p2p, icp_p2pl, fgr, ransac; absent from the training-only build), then
/// hdmnet, then hdmnet_icp (HDMNet refined by ICP, when both are there), then hdmnet_robust (the robust mode, with
/// RANSAC as its fallback when the build has it).
MethodRegistry default_method_registry();

/// True for the methods of default_method_registry() that run the network and read a checkpoint from their "model"
/// setting (hdmnet, hdmnet_icp, hdmnet_icp_fast, hdmnet_robust): the ones a front end gives its --model or the
/// shipped model.
bool method_uses_model(const std::string& name);

/// HDMNet's registry name as the front ends offer it: `refine` "none", "icp" or "icp_fast" (hdmnet, hdmnet_icp,
/// hdmnet_icp_fast), or the robust mode (hdmnet_robust). Throws Error on another refinement, or on the robust mode
/// with one (the robust mode ends with its own checks, not with ICP).
std::string hdmnet_method_name(const std::string& refine, bool robust);

/// A front end's MethodConfig: `seed` for the input's sampling and the method's own draws, `num_threads` for the
/// method's OpenMP work per call (Open3D's ICP, features, RANSAC), the method's `settings`.
MethodConfig front_end_config(uint64_t seed, int num_threads, std::map<std::string, std::string> settings);

/// The process-wide settings of the libraries under the methods, once, in `main` or at a module's import, never
/// inside a registration: LibTorch's intra-op thread count (model::configure_runtime; `torch_threads` <= 0: every
/// core) and Open3D's log level (errors only: its warnings reach the results as messages instead). Library calls
/// never change either, so registrations may run from several threads at once.
void configure_libraries(int torch_threads);

}  // namespace hdmnet
