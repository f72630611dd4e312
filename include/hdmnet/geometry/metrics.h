// Registration metrics (docs/guide/evaluating.md): RTE, RRE, success, recall, and statistics over successful
// pairs.
#pragma once

#include <vector>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::geometry {

/// Success thresholds of the benchmark: RTE < 2 m and RRE < 5 deg.
struct SuccessCriteria {
  double max_rte_m = 2.0;
  double max_rre_deg = 5.0;
  /// The one success rule of every count (recall, the flag's failures, the calibrations): both errors strictly below.
  /// NaN errors fail.
  bool met(double rte_m, double rre_deg) const { return rte_m < max_rte_m && rre_deg < max_rre_deg; }
};

/// Relative translation error |t_est - t_gt| in metres.
double rte_m(const Transform& T_est, const Transform& T_gt);
/// Relative rotation error arccos(clip((tr(R_est^T R_gt) - 1) / 2, -1, 1)) in degrees.
double rre_deg(const Transform& T_est, const Transform& T_gt);

struct PairError {
  double rte_m = 0.0;
  double rre_deg = 0.0;
  bool success = false;
};
PairError evaluate_pair(const Transform& T_est, const Transform& T_gt, const SuccessCriteria& criteria = {});

/// Aggregates over a set of pairs: recall over all pairs; mean and population std (divide by n) over the
/// successful pairs only (the paper's convention). Means and stds are NaN when no pair succeeded.
struct ErrorSummary {
  std::size_t pairs = 0;
  std::size_t successes = 0;
  double recall = 0.0;
  double rte_mean_m = 0.0, rte_std_m = 0.0;
  double rre_mean_deg = 0.0, rre_std_deg = 0.0;
};
ErrorSummary summarize(const std::vector<PairError>& errors);

/// Recall curve (paper Fig. 3): for each threshold, the fraction of all pairs whose RTE (or RRE) is below it.
/// A failed run (e.g. an exception) enters as an infinite error.
std::vector<double> recall_curve_rte(const std::vector<PairError>& errors, const std::vector<double>& thresholds_m);
std::vector<double> recall_curve_rre(const std::vector<PairError>& errors, const std::vector<double>& thresholds_deg);

}  // namespace hdmnet::geometry
