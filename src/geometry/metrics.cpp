#include "hdmnet/geometry/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hdmnet::geometry {

double rte_m(const Transform& T_est, const Transform& T_gt) {
  return (T_est.translation() - T_gt.translation()).norm();
}

double rre_deg(const Transform& T_est, const Transform& T_gt) {
  const double c = ((T_est.linear().transpose() * T_gt.linear()).trace() - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

PairError evaluate_pair(const Transform& T_est, const Transform& T_gt, const SuccessCriteria& criteria) {
  PairError e;
  e.rte_m = rte_m(T_est, T_gt);
  e.rre_deg = rre_deg(T_est, T_gt);
  e.success = criteria.met(e.rte_m, e.rre_deg);
  return e;
}

ErrorSummary summarize(const std::vector<PairError>& errors) {
  ErrorSummary s;
  s.pairs = errors.size();
  double rte_sum = 0, rre_sum = 0;
  for (const auto& e : errors)
    if (e.success) {
      ++s.successes;
      rte_sum += e.rte_m;
      rre_sum += e.rre_deg;
    }
  s.recall = s.pairs ? static_cast<double>(s.successes) / static_cast<double>(s.pairs) : 0.0;
  if (s.successes == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    s.rte_mean_m = s.rte_std_m = s.rre_mean_deg = s.rre_std_deg = nan;
    return s;
  }
  const double n = static_cast<double>(s.successes);
  s.rte_mean_m = rte_sum / n;
  s.rre_mean_deg = rre_sum / n;
  double rte_var = 0, rre_var = 0;  // two-pass: numerically stable
  for (const auto& e : errors)
    if (e.success) {
      rte_var += (e.rte_m - s.rte_mean_m) * (e.rte_m - s.rte_mean_m);
      rre_var += (e.rre_deg - s.rre_mean_deg) * (e.rre_deg - s.rre_mean_deg);
    }
  s.rte_std_m = std::sqrt(rte_var / n);
  s.rre_std_deg = std::sqrt(rre_var / n);
  return s;
}

namespace {
template <class Get>
std::vector<double> curve(const std::vector<PairError>& errors, const std::vector<double>& thresholds, Get get) {
  std::vector<double> out;
  out.reserve(thresholds.size());
  for (double t : thresholds) {
    std::size_t k = 0;
    for (const auto& e : errors) k += get(e) < t ? 1 : 0;
    out.push_back(errors.empty() ? 0.0 : static_cast<double>(k) / static_cast<double>(errors.size()));
  }
  return out;
}
}  // namespace

std::vector<double> recall_curve_rte(const std::vector<PairError>& errors, const std::vector<double>& thresholds_m) {
  return curve(errors, thresholds_m, [](const PairError& e) { return e.rte_m; });
}
std::vector<double> recall_curve_rre(const std::vector<PairError>& errors, const std::vector<double>& thresholds_deg) {
  return curve(errors, thresholds_deg, [](const PairError& e) { return e.rre_deg; });
}

}  // namespace hdmnet::geometry
