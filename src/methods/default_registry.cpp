#include "hdmnet/methods/default_registry.h"

#include "hdmnet/methods/robust_registration.h"
#include "hdmnet/methods/verification.h"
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
  add_robust_method(r);  // after ransac, its fallback; it verifies its own hypotheses and fallback
  // Every other HDMNet estimate is verified once, after the refinement where there is one (the refined methods were
  // composed from the unverified network above).
  for (const char* name : {"hdmnet", "hdmnet_icp", "hdmnet_icp_fast"}) {
    if (!r.has(name)) continue;
    r.wrap(name, [](std::unique_ptr<RegistrationMethod> method, MethodConfig& c) {
      VerificationOptions o;
      return read_verification(c, o) ? make_verified_method(std::move(method), o) : std::move(method);
    });
  }
  return r;
}

bool method_uses_model(const std::string& name) {
  return name == "hdmnet" || name == "hdmnet_icp" || name == "hdmnet_icp_fast" || name == "hdmnet_robust";
}

}  // namespace hdmnet
