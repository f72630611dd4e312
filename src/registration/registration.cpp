// The one call to register two raw scans (include/hdmnet/registration/registration.h).
#include "hdmnet/registration/registration.h"

#include "hdmnet/core/timing.h"

namespace hdmnet {

std::vector<std::pair<std::string, double>> timing_values(const Timings& t) {
  return {{"preprocess", t.preprocess_ms}, {"network", t.network_ms},           {"refine", t.refinement_ms},
          {"fallback", t.fallback_ms},     {"verification", t.verification_ms}, {"method", t.method_ms},
          {"end_to_end", t.end_to_end_ms}};
}

std::vector<std::pair<std::string, double>> verification_values(const Verification& v) {
  if (!v.measured) return {};
  return {{"overlap", v.overlap}, {"constraint", v.constraint}, {"slip_ratio", v.slip_ratio},
          {"slip_m", v.slip_m},   {"turn_ratio", v.turn_ratio}, {"turn_deg", v.turn_deg}};
}

RegistrationResult register_scans(RegistrationMethod& method, const PointCloud& source, const PointCloud& target) {
  const auto t0 = SteadyClock::now();
  const geometry::PreparedPair in = prepare_pair(source, target, method.preprocessing());
  std::string warning = method.check_scan(source);  // both scans come from one sensor: the source speaks for both
  const double preprocess_ms = ms_since(t0);
  RegistrationResult r = method.register_pair(in.source, in.target);
  r.warning = std::move(warning);
  r.timings.preprocess_ms = preprocess_ms;
  r.timings.end_to_end_ms = preprocess_ms + r.timings.method_ms;
  return r;
}

}  // namespace hdmnet
