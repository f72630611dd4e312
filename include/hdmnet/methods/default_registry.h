// Every registration method of this build in one registry: the layer above the method libraries, for front ends
// (the CLI, the Python module) and for programs that want methods by name.
#pragma once

#include <string>

#include "hdmnet/core/method_registry.h"

namespace hdmnet {

/// The classical methods (identity, icp_p2p, icp_p2pl, fgr, ransac; absent from the training-only build), then
/// hdmnet, then hdmnet_icp (HDMNet refined by ICP, when both are there), then hdmnet_robust (the robust mode, with
/// RANSAC as its fallback when the build has it).
MethodRegistry default_method_registry();

/// True for the methods of default_method_registry() that run the network and read a checkpoint from their "model"
/// setting (hdmnet, hdmnet_icp, hdmnet_icp_fast, hdmnet_robust): the ones a front end gives its --model or the
/// shipped model.
bool method_uses_model(const std::string& name);

}  // namespace hdmnet
