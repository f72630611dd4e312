#include "hdmnet/methods/default_registry.h"

#include "hdmnet/methods/robust_registration.h"
#include "hdmnet/model/methods.h"
#if HDMNET_WITH_CLASSICAL
#include "hdmnet/classical/registry.h"
#endif

namespace hdmnet {

MethodRegistry default_method_registry() {
  MethodRegistry r;
#if HDMNET_WITH_CLASSICAL
  add_classical_methods(r);
#endif
  add_model_methods(r);
#if HDMNET_WITH_CLASSICAL
  add_refined_method(r, "hdmnet_icp", "HDMNet + ICP", "hdmnet");
  add_refined_method(r, "hdmnet_icp_fast", "HDMNet + fast ICP", "hdmnet", fast_refinement());
#endif
  add_robust_method(r);  // after ransac, its fallback
  return r;
}

bool method_uses_model(const std::string& name) {
  return name == "hdmnet" || name == "hdmnet_icp" || name == "hdmnet_icp_fast" || name == "hdmnet_robust";
}

}  // namespace hdmnet
