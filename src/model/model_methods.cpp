// HDMNet in the evaluator's method registry (include/hdmnet/eval/method_registry.h).
#include "hdmnet/eval/method_registry.h"
#include "hdmnet/model/hdmnet_registration.h"

namespace hdmnet {

void add_model_methods(MethodRegistry& registry) {
  registry.add("hdmnet", "HDMNet", [](MethodConfig& c) -> std::unique_ptr<RegistrationMethod> {
    model::HDMNetRegistrationOptions o;
    o.model_path = c.get_string("model", "");  // `hdmnet eval --model PATH` sets hdmnet.model
    o.device = c.get_string("device", "cpu");
    o.seed = c.seed;
    return std::make_unique<model::HDMNetRegistration>(o);
  });
}

}  // namespace hdmnet
