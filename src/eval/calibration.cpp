#include "hdmnet/eval/calibration.h"

#include <algorithm>
#include <cmath>

#include "hdmnet/core/atomic_file.h"
#include "hdmnet/core/error.h"
#include "hdmnet/viz/plot.h"

namespace hdmnet {

ConfidenceCalibration calibrate_min_confidence(const std::vector<PairRecord>& records, const std::string& method,
                                               const SuccessCriteria& criteria, double max_success_declined) {
  if (!(max_success_declined >= 0 && max_success_declined <= 1))
    throw Error("calibrate: the share of successes that may be declined must be in [0, 1]");
  std::vector<std::pair<double, bool>> scored;  // (confidence, success)
  for (const auto& r : records) {
    if (r.method != method || !r.has_estimate || !std::isfinite(r.confidence)) continue;
    const bool success = r.rte_m < criteria.max_rte_m && r.rre_deg < criteria.max_rre_deg;
    scored.emplace_back(r.confidence, success);
  }
  if (scored.empty()) throw Error("calibrate: no record of '" + method + "' with an estimate and a confidence");
  std::sort(scored.begin(), scored.end());
  ConfidenceCalibration c;
  c.pairs = scored.size();
  for (const auto& s : scored) c.failures += !s.second;
  const std::size_t successes = c.pairs - c.failures;
  std::vector<double> good;  // ascending, as scored
  for (const auto& s : scored)
    if (s.second) good.push_back(s.first);
  if (!good.empty())
    c.accept_confidence =
        good.size() % 2 ? good[good.size() / 2] : 0.5 * (good[good.size() / 2 - 1] + good[good.size() / 2]);
  // Candidate thresholds: 0 (decline nothing) and each distinct confidence (decline everything below it).
  std::vector<double> candidates = {0.0};
  for (const auto& s : scored)
    if (s.first > candidates.back()) candidates.push_back(s.first);
  double best = 0;
  std::size_t below = 0, fail_below = 0;
  for (double t : candidates) {
    while (below < scored.size() && scored[below].first < t) fail_below += !scored[below++].second;
    const double ff = c.failures ? static_cast<double>(fail_below) / static_cast<double>(c.failures) : 0.0;
    const double sf = successes ? static_cast<double>(below - fail_below) / static_cast<double>(successes) : 0.0;
    c.thresholds.push_back(t);
    c.failure_fraction.push_back(ff);
    c.success_fraction.push_back(sf);
    if (c.failures && successes && sf <= max_success_declined && ff > best) {
      best = ff;
      c.min_confidence = t;
      c.failures_declined = fail_below;
      c.successes_declined = below - fail_below;
    }
  }
  return c;
}

void write_calibration_png(const std::string& path, const ConfidenceCalibration& c, const std::string& title) {
  viz::Plot p;
  p.title = title;
  p.x.label = "confidence threshold (declined below it)";
  p.x.log_scale = true;
  p.y.label = "declined (%)";
  p.y.min = 0;
  p.y.max = 1;
  p.y.tick_label_scale = 100;
  viz::Series f{"failures declined", {}, {}}, s{"successes declined", {}, {}};
  for (std::size_t i = 0; i < c.thresholds.size(); ++i) {
    if (!(c.thresholds[i] > 0)) continue;  // the log axis: 0 (decline nothing) is the left end
    f.x.push_back(c.thresholds[i]);
    f.y.push_back(c.failure_fraction[i]);
    s.x.push_back(c.thresholds[i]);
    s.y.push_back(c.success_fraction[i]);
  }
  p.series = {f, s};
  if (c.min_confidence > 0) {
    viz::Series chosen{"chosen threshold", {c.min_confidence, c.min_confidence}, {0, 1}};
    chosen.dashed = true;
    p.series.push_back(chosen);
  }
  p.legend = viz::LegendPosition::kTopLeft;
  write_file_atomically(path, viz::render_png(p));
}

}  // namespace hdmnet
