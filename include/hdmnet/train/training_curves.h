// The loss and validation curves of a training run, kept in the checkpoint and drawn as one PNG.
#pragma once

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
  std::vector<double> hours, step, recall, rte_m, rre_deg;
};
/// Throws FileError naming the log and line when a line is not JSON.
BudgetCurve read_budget_curve(const std::string& log_path, const std::string& label);
/// Two panels, validation recall and RTE against training hours, one line per run (equal-budget comparisons).
void write_budget_png(const std::string& path, const std::vector<BudgetCurve>& runs);

}  // namespace hdmnet::train
