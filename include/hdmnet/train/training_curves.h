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

}  // namespace hdmnet::train
