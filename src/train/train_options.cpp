// The trainer's options, stages and step profile as text and JSON (include/hdmnet/train/trainer.h).
#include <cstdio>
#include <string>

#include "hdmnet/core/error.h"
#include "hdmnet/train/trainer.h"

namespace hdmnet::train {

void ArchitectureSwitches::apply(model::HDMNetOptions& m) const {
  if (double_matching) m.double_matching = *double_matching;
  if (sparse_to_denser) m.sparse_to_denser = *sparse_to_denser;
  if (feature_similarity) m.feature_similarity = *feature_similarity;
  if (mask) m.mask = *mask;
  if (hregnet_mode) m.hregnet_mode = *hregnet_mode;
}

std::string ArchitectureSwitches::first_conflict(const model::HDMNetOptions& m) const {
  auto differs = [](const std::optional<bool>& want, bool have) { return want && *want != have; };
  if (differs(double_matching, m.double_matching)) return "double_matching";
  if (differs(sparse_to_denser, m.sparse_to_denser)) return "sparse_to_denser";
  if (differs(feature_similarity, m.feature_similarity)) return "feature_similarity";
  if (differs(mask, m.mask)) return "mask";
  if (differs(hregnet_mode, m.hregnet_mode)) return "hregnet_mode";
  return "";
}

Stage parse_stage(const std::string& name) {
  if (name == "detector") return Stage::kDetector;
  if (name == "descriptor") return Stage::kDescriptor;
  if (name == "full") return Stage::kFull;
  throw Error("unknown training stage '" + name + "' (expected detector, descriptor or full)");
}

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::kDetector:
      return "detector";
    case Stage::kDescriptor:
      return "descriptor";
    case Stage::kFull:
      return "full";
  }
  return "?";
}

nlohmann::json TrainOptions::to_json() const {
  auto data = [](const DatasetSpec& d) {
    return nlohmann::json{{"format", d.format == DatasetFormat::kKitti ? "kitti" : "nuscenes"},
                          {"root", d.root},
                          {"sequences", d.sequences},
                          {"pair_lists", d.pair_lists},
                          {"gap", d.gap},
                          {"min_gap", d.min_gap},
                          {"gap_share", d.gap_share}};
  };
  return {{"stage", stage_name(stage)},
          {"model", model.to_json()},
          {"init_checkpoint", init_checkpoint},
          {"sensor_mounting", sensor_mounting},
          {"num_points", num_points},
          {"keypoints", keypoints},
          {"train_data", data(train_data)},
          {"val_data", data(val_data)},
          {"epochs", epochs},
          {"choose_best_afresh", choose_best_afresh},
          {"batch_size", batch_size},
          {"lr", lr},
          {"lr_step_epochs", lr_step_epochs},
          {"lr_gamma", lr_gamma},
          {"alpha", alpha},
          {"matching_temperature", matching_temperature},
          {"full_matching_weight", full_matching_weight},
          {"train_detector", train_detector},
          {"detector_loss_weight", detector_loss_weight},
          {"coarse_position_weight", coarse_position_weight},
          {"coarse_confidence_weight", coarse_confidence_weight},
          {"fine_layers_only", fine_layers_only},
          {"descriptor_loss", descriptor_loss},
          {"device", device},
          {"grad_clip_norm", grad_clip_norm},
          {"freeze_batch_norm", freeze_batch_norm},
          {"seed", seed},
          {"checkpoint_every_steps", checkpoint_every_steps},
          {"augment_yaw_deg", augment_yaw_deg},
          {"augment_tilt_deg", augment_tilt_deg},
          {"augment_reverse", augment_reverse},
          {"max_steps_per_epoch", max_steps_per_epoch},
          {"max_val_pairs", max_val_pairs},
          {"val_both_directions", val_both_directions},
          {"val_min_gap", val_min_gap}};
}

const std::vector<std::string>& options_kept_on_resume() {
  static const std::vector<std::string> keys = {"lr",
                                                "lr_gamma",
                                                "lr_step_epochs",
                                                "alpha",
                                                "batch_size",
                                                "descriptor_loss",
                                                "detector_loss_weight",
                                                "full_matching_weight",
                                                "matching_temperature",
                                                "grad_clip_norm",
                                                "coarse_confidence_weight",
                                                "coarse_position_weight",
                                                "fine_layers_only",
                                                "train_detector",
                                                "freeze_batch_norm",
                                                "augment_yaw_deg",
                                                "augment_tilt_deg",
                                                "augment_reverse"};
  return keys;
}

const std::vector<std::string>& options_free_on_resume() {
  static const std::vector<std::string> keys = {
      // Held by checks of their own: the architecture against the checkpoint's, the mounting against its metadata.
      "stage", "model", "sensor_mounting",
      // Read only when a run starts (a resumed run keeps its sizes).
      "init_checkpoint", "num_points", "keypoints",
      // How long, on what pairs in what order, how often.
      "train_data", "val_data", "seed", "epochs", "choose_best_afresh", "device", "checkpoint_every_steps",
      "max_steps_per_epoch", "max_val_pairs", "val_both_directions", "val_min_gap"};
  return keys;
}

PhaseClock::PhaseClock() : last_(SteadyClock::now()) {}

void PhaseClock::restart() { last_ = SteadyClock::now(); }

void PhaseClock::mark(const char* phase) {
  const double dt = seconds_since(last_);
  last_ = SteadyClock::now();
  for (auto& [name, secs] : seconds_)
    if (name == phase) {
      secs += dt;
      return;
    }
  seconds_.emplace_back(phase, dt);
}

nlohmann::json StepProfile::to_json() const {
  nlohmann::json p = nlohmann::json::object();
  for (const auto& [name, secs] : phases) p[name] = secs;
  return {{"steps", steps},
          {"batch_size", batch_size},
          {"seconds_per_step", seconds_per_step},
          {"pairs_per_s", pairs_per_s},
          {"phase_seconds_per_step", p}};
}

std::string StepProfile::to_markdown() const {
  std::string out = "| phase | ms per step | share |\n|---|---|---|\n";
  char line[160];
  for (const auto& [name, secs] : phases) {
    std::snprintf(line, sizeof line, "| %s | %.1f | %.1f%% |\n", name.c_str(), secs * 1e3,
                  seconds_per_step > 0 ? 100.0 * secs / seconds_per_step : 0.0);
    out += line;
  }
  std::snprintf(line, sizeof line, "| **step** (batch %d, %d steps) | %.1f | %.2f pairs/s |\n", batch_size, steps,
                seconds_per_step * 1e3, pairs_per_s);
  return out + line;
}

}  // namespace hdmnet::train
