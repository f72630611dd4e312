// The loss and validation curves of a training run, kept in the checkpoint and drawn as one PNG.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hdmnet::train {

class TrainingCurves {
 public:
  void add_train(int64_t step, double loss);
  void add_val(int64_t step, double loss, double recall, double rte_mean_m, double rre_mean_deg);
  nlohmann::json to_json() const;
  static TrainingCurves from_json(const nlohmann::json& j);
  /// Three panels: training and validation loss against step (log scale), validation recall, validation RTE / RRE.
  void write_png(const std::string& path) const;
  std::size_t train_points() const { return train_step_.size(); }

 private:
  std::vector<double> train_step_, train_loss_;
  std::vector<double> val_step_, val_loss_, val_recall_, val_rte_, val_rre_;
};

/// One run's validations against its cumulative training time, read from its train_log.jsonl (a resumed run's log
/// holds one segment per invocation, each timed from its own start; the segments are laid end to end).
struct BudgetCurve {
  std::string label;
  std::vector<double> hours, step, recall, rte_m, rre_deg, loss, pairs;
  double end_hours = 0;  ///< where the log's last timed record lies (the run's whole training time)
};
/// Throws FileError naming the log and line when a line is not JSON.
BudgetCurve read_budget_curve(const std::string& log_path, const std::string& label);
/// Stages of one lineage (each run continues the previous one's weights): shifts each run's hours to start where
/// the previous run ended (the first at start_hours), so that the x axis is the lineage's cumulative training time.
void chain_budget_curves(std::vector<BudgetCurve>& runs, double start_hours = 0);
/// The validations from `first_step` to `last_step` only (a run whose objective changed: a trend is only meaningful
/// at a fixed objective); with a finite last_step, end_hours becomes the hours of the last one kept.
BudgetCurve validations_between(const BudgetCurve& run, double first_step,
                                double last_step = std::numeric_limits<double>::infinity());

/// The trend of a validation metric against training time, for asking what more compute would buy (an
/// extrapolation, not a measurement), fitted by least squares to the finite points with hours > 0:
/// linear:    y        = intercept + slope_per_decade * log10(hours);
/// power law: log10(y) = intercept + slope_per_decade * log10(hours), i.e. y ~ hours^slope (errors, miss rates).
struct LogTrend {
  bool power_law = false;
  double intercept = 0, slope_per_decade = 0;
  double residual_sd = 0;  ///< standard deviation about the line, in the fitted scale (log10 units for a power law)
  double slope_se = 0;     ///< the slope's standard error, residual_sd / sqrt(sum (u - mean u)^2): how far the
                           ///< extrapolation can be trusted when the points span a short range of hours
  std::size_t points = 0;
  double at(double hours) const;
};
/// Throws hdmnet::Error when fewer than 3 usable points (a power law uses only y > 0) or their hours do not differ.
LogTrend fit_log_trend(const std::vector<double>& hours, const std::vector<double>& y, bool power_law = false);
/// A run's validation miss rate, 1 - recall, with half a pair added (0.5 / pairs) so that a validation that missed
/// no pair still has a finite logarithm: the quantity to fit a power law to.
std::vector<double> miss_rates(const BudgetCurve& run);

/// A metric's fitted trend drawn as a dashed line from `from_hours` to `to_hours` (budget_png's projection).
struct TrendLine {
  std::string label;
  std::optional<LogTrend> miss_rate, rte_m;  ///< either may be missing (not fitted); recall is drawn as
  double miss_offset = 0;                    ///< 1 - (miss_rate - miss_offset): the fit's half pair taken off again
  double from_hours = 0, to_hours = 0;
};

/// Two panels, validation recall and RTE against training hours, one line per run (equal-budget comparisons);
/// with a trend, its dashed lines too, on a logarithmic hours axis.
void write_budget_png(const std::string& path, const std::vector<BudgetCurve>& runs, const TrendLine* trend = nullptr);

}  // namespace hdmnet::train
