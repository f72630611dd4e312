#include "hdmnet/methods/default_registry.h"

#include "hdmnet/methods/robust_registration.h"
#include "hdmnet/methods/verification.h"
#include "hdmnet/model/methods.h"
#include "hdmnet/model/runtime.h"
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

std::string hdmnet_method_name(const std::string& refine, bool robust) {
  if (refine != "none" && refine != "icp" && refine != "icp_fast")
    throw Error("refine must be none, icp or icp_fast, got '" + refine + "'");
  if (robust && refine != "none")
    throw Error("the robust mode cannot be refined by ICP (refine " + refine + "): it ends with its own checks");
  return robust ? "hdmnet_robust" : refine == "none" ? "hdmnet" : "hdmnet_" + refine;
}

MethodConfig front_end_config(uint64_t seed, int num_threads, std::map<std::string, std::string> settings) {
  MethodConfig config;  // the dataset's input (voxel 0.3 m, 16384 points), as hdmnet eval prepares it
  config.preprocess.seed = seed;
  config.seed = seed;
  config.num_threads = num_threads;
  config.settings = std::move(settings);
  return config;
}

void configure_libraries(int torch_threads) {
  model::configure_runtime(torch_threads);
#if HDMNET_WITH_CLASSICAL
  quiet_open3d_logging();
#endif
}

}  // namespace hdmnet
