// HDMNet in a method registry (include/hdmnet/registration/method_registry.h). Light header: no torch.
#pragma once

#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/registration/method_registry.h"

namespace hdmnet {

namespace model {
/// HDMNet's options as the "hdmnet" method reads them from a MethodConfig (model, device, min_confidence; seed and
/// threads from the config), for methods that build an HDMNetRegistration of their own (the robust mode).
HDMNetRegistrationOptions registration_options(MethodConfig& config);
}  // namespace model

/// Adds "hdmnet". Options: hdmnet.model (a checkpoint; empty = random weights, with a warning on stderr),
/// hdmnet.device (cpu, or cuda with a CUDA LibTorch). MethodConfig::seed is the sampling seed; LibTorch's thread
/// count is the process's (configure_libraries).
void add_model_methods(MethodRegistry& registry);

}  // namespace hdmnet
