// Every registration method of this build in one registry: the layer above the method libraries, for front ends
// (the CLI, the Python module) and for programs that want methods by name.
#pragma once

#include "hdmnet/core/method_registry.h"

namespace hdmnet {

/// The classical methods (identity, icp_p2p, icp_p2pl, fgr, ransac; absent from the training-only build), then
/// hdmnet, then hdmnet_icp (HDMNet refined by ICP, when both are there).
MethodRegistry default_method_registry();

}  // namespace hdmnet
