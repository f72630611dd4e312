// HDMNet in a method registry (include/hdmnet/core/method_registry.h). Light header: no torch.
#pragma once

#include "hdmnet/core/method_registry.h"

namespace hdmnet {

/// Adds "hdmnet". Options: hdmnet.model (a checkpoint; empty = random weights, with a warning on stderr),
/// hdmnet.device (cpu, or cuda with a CUDA LibTorch). MethodConfig::num_threads is LibTorch's thread count during
/// each registration (restored after), MethodConfig::seed the sampling seed.
void add_model_methods(MethodRegistry& registry);

}  // namespace hdmnet
