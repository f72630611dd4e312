// Training of HDMNet (docs/design/model.md "Training stages"): the three stages, Adam + StepLR, validation every epoch,
// atomic checkpoints with exact resume, JSONL log and curve plots, data-parallel over c10d Gloo.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "hdmnet/core/timing.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/model/options.h"
#include "hdmnet/train/distributed.h"

namespace hdmnet::train {

enum class Stage {
  kDetector,    ///< 1a: detector with the probabilistic chamfer loss
  kDescriptor,  ///< 1b: descriptor with chamfer + matching loss, detector frozen
  kFull,        ///< 2: the whole network with the registration loss, detector frozen
};
Stage parse_stage(const std::string& name);  ///< "detector", "descriptor", "full"
const char* stage_name(Stage stage);

/// The architecture switches of Table 2 (ablations) and the HRegNet mode, each applied on top of the preset or of the
/// --init checkpoint's options; unset = keep theirs. With --init, the weights that the switch leaves in place (the
/// pyramid, for every switch) are carried over and the others start fresh (model::with_architecture): a shared
/// stage-1 pyramid, then each variant's stage 2, as the paper's ablations are trained.
struct ArchitectureSwitches {
  std::optional<bool> double_matching, sparse_to_denser, feature_similarity, mask, hregnet_mode;
  void apply(model::HDMNetOptions& m) const;
  /// The first switch that `m` does not already have ("" when it has them all).
  std::string first_conflict(const model::HDMNetOptions& m) const;
};

struct TrainOptions {
  Stage stage = Stage::kFull;
  model::HDMNetOptions model = model::HDMNetOptions::small();
  std::string init_checkpoint;  ///< the previous stage's checkpoint (its options replace `model`)
  /// Sampling sizes applied on top of `model` or of the --init checkpoint's options (0 / empty: keep them): the
  /// weights do not depend on them, so a model can continue at more points (model::with_sampling).
  int num_points = 0;
  std::vector<int> keypoints;  ///< layers 1, 2, 3
  ArchitectureSwitches architecture;
  DatasetSpec train_data, val_data;
  /// The training scans' mounting (model::sensor_mounting: "kitti", "nuscenes"). Given, the loaders turn every scan
  /// into KITTI's axes (LoaderOptions::T_network_sensor) and the checkpoint says it was trained in them, so a model
  /// trained on nuScenes-layout scans starts from, and stays compatible with, a KITTI model. Empty: the data's own
  /// axes (the checkpoint records them: nuscenes for nuScenes-layout data).
  std::string sensor_mounting;
  /// The sensor of the training scans, as its checkpoints record it (metadata "sensor": name, beams,
  /// elevations_deg, ...; sim::sensor_record), which tells HDMNetRegistration::check_scan what its scans look like.
  /// Null: the simulated data's own (simulated_sensor), none for real data.
  nlohmann::json sensor;
  std::string out_dir;

  int epochs = 20;
  int batch_size = 4;       ///< pairs per step on each rank
  double lr = 1e-3;         ///< the paper's 0.0095 may be a typo; HRegNet uses 1e-3 (docs/design/model.md "Departures")
  int lr_step_epochs = 10;  ///< StepLR: lr * gamma every this many epochs
  double lr_gamma = 0.5;
  double alpha = 1.8;  ///< rotation weight of the registration loss (1.8 KITTI, 2.1 nuScenes)
  /// Temperature T of the matching loss (paper: 0.1; docs/design/model.md "Losses"). Smaller T sharpens the soft
  /// assignment early in training.
  double matching_temperature = 0.1;
  /// Stage full only: weight of the matching loss added to the registration loss (paper: 0, registration alone).
  /// A positive weight keeps training the descriptors on their own signal while the matching layers learn.
  double full_matching_weight = 0.0;
  /// Stage full only (our addition; the paper freezes the detector): the detector learns too, with
  /// detector_loss_weight times the probabilistic chamfer loss added.
  bool train_detector = false;
  double detector_loss_weight = 1.0;
  /// Stage full only (our addition): the coarse layer's model::correspondence_loss added, its position term (the
  /// correspondences' capped errors) times coarse_position_weight and its confidence term (cross-entropy) times
  /// coarse_confidence_weight; 0 = the spec (the transform's loss alone).
  double coarse_position_weight = 0.0;
  double coarse_confidence_weight = 0.0;
  /// Stage full only (our addition): the fine layers (2 and 1) alone learn, from the registration loss alone; the
  /// feature pyramid and the coarse layer keep their weights and BatchNorm statistics, so the coarse estimate, and
  /// the pairs it registers, stay the start's. For a loss that reweighs what the fine layers decide (`alpha`)
  /// without retraining what decides whether a pair registers at all.
  bool fine_layers_only = false;
  /// The descriptor objective: "matching" (the paper's) or "nce" (model::contrastive_descriptor_loss, our addition).
  std::string descriptor_loss = "matching";
  double grad_clip_norm = 10.0;    ///< 0 = no clipping
  bool freeze_batch_norm = false;  ///< BatchNorm uses its running statistics (makes DDP equal a combined batch)
  uint64_t seed = 0;
  int checkpoint_every_steps = 50;
  int log_every_steps = 10;
  bool resume = false;              ///< continue from OUT/last.pt exactly where it stopped
  bool choose_best_afresh = false;  ///< with resume: forget the run's best validation loss (its validation pairs
                                    ///< changed in a way the run cannot see, e.g. regenerated in place)
  double augment_yaw_deg = 45.0;    ///< source rotated by a uniform yaw in +-this (the paper's 45); 0 = off
  double augment_tilt_deg = 1.0;    ///< and pitch / roll in +-this
  bool augment_reverse = false;     ///< swap source and target of half the pairs (our addition; docs/experiments.md)
  int loader_threads = 2;
  std::size_t cache_bytes = 0;  ///< voxelised scans kept in memory by the loaders (LoaderOptions::cache_bytes)
  /// LibTorch device of the network and batches ("cpu", "cuda", "cuda:1"); data loading stays on the CPU.
  std::string device = "cpu";
  int max_steps_per_epoch = 0;       ///< 0 = the whole epoch
  int max_val_pairs = 0;             ///< 0 = every validation pair; else this many, spread evenly over the list
  bool val_both_directions = false;  ///< validate on each pair and on its reverse (with_reversed_pairs)
  /// Varied spacing (our addition): > 0 adds a second validation on pairs val_min_gap..gap-1 apart (max_val_pairs of
  /// them, spread evenly, both directions as the first), and best.pt is chosen on the two validation losses weighted
  /// as the training pairs are (longest_spacing_share(train_data) at `gap`). 0: the validation at `gap` alone.
  int val_min_gap = 0;
  int max_total_steps = 0;  ///< stop (with a checkpoint) after this many steps in this run; 0 = no limit
  double max_hours = 0;     ///< stop (with a checkpoint) after this wall time; 0 = no limit
  /// Polled after every step: true stops the run with a checkpoint, as max_hours does (`hdmnet train` sets it on
  /// SIGINT / SIGTERM, so that Ctrl-C or a scheduler's kill loses no steps). With several ranks, one rank's request
  /// stops them all at the same step. Not part of the run's options.json.
  std::function<bool()> stop_requested;

  nlohmann::json to_json() const;
};

/// The keys of TrainOptions::to_json() that `resume` refuses to change: how the run learns (the rate and its
/// schedule, the losses, the batch, the augmentation). A script's default would otherwise replace the run's own.
const std::vector<std::string>& options_kept_on_resume();
/// The other keys of TrainOptions::to_json(): what a resume may change (how long, how often it checkpoints, logs and
/// validates, the data, threads), or what is held by checks of its own (the architecture against the checkpoint,
/// the sensor mounting). Every key is in one of the two lists, so that an option added later is a choice.
const std::vector<std::string>& options_free_on_resume();

struct EpochValidation {
  double loss = 0;
  double recall = 0, rte_mean_m = 0, rre_mean_deg = 0;
  /// Per layer (1..3): the share of source keypoints whose descriptor-space nearest neighbour is within 1 m of its
  /// true position (model::descriptor_inlier_ratio), averaged over the validation pairs.
  std::array<double, 3> inlier_ratio{};
  /// Per layer: model::keypoint_repeatability (a target keypoint within 1 m of each moved source keypoint).
  std::array<double, 3> repeatability{};
  /// Stage full: model::confident_inlier_ratio of the coarse layer's 5 most confident correspondences.
  double coarse_top5_inlier_ratio = 0;
  /// Stage full, per layer (1..3; 3 = coarse): recall, RTE and RRE of that layer's own cumulative estimate.
  std::array<double, 3> layer_recall{}, layer_rte_m{}, layer_rre_deg{};
  std::size_t pairs = 0;
};

/// Wall time by named phase, accumulated in the order the phases first appear.
class PhaseClock {
 public:
  PhaseClock();
  /// Charges the time since the previous mark (or the clock's creation) to `phase`.
  void mark(const char* phase);
  void restart();  ///< the next mark counts from now
  const std::vector<std::pair<std::string, double>>& seconds() const { return seconds_; }

 private:
  std::vector<std::pair<std::string, double>> seconds_;
  SteadyClock::time_point last_;
};

/// Where a training step's time goes (Trainer::benchmark): mean seconds per step by phase, in step order:
/// load (waiting for the loader, augmentation), batch, pyramid (both clouds), coarse, fine2, fine1 (stage full),
/// loss, backward, all-reduce (distributed), optimizer (clipping, Adam, the loss read back).
struct StepProfile {
  std::vector<std::pair<std::string, double>> phases;
  int steps = 0;
  int batch_size = 0;
  double seconds_per_step = 0;
  double pairs_per_s = 0;
  nlohmann::json to_json() const;
  std::string to_markdown() const;  ///< a table: phase, ms per step, share
};

/// Runs training. Rank 0 writes OUT/last.pt (every checkpoint_every_steps and each epoch end), OUT/best.pt (lowest
/// validation loss), OUT/train_log.jsonl, OUT/curves.png and OUT/options.json; every rank reads the same
/// checkpoint on --resume.
class Trainer {
 public:
  explicit Trainer(TrainOptions options, std::unique_ptr<Distributed> distributed = nullptr);
  ~Trainer();
  /// True when every epoch ran; false when --max-steps / --max-hours stopped it first (resume with --resume).
  bool run();
  /// Trains `warmup + steps` steps exactly as run() does, but writes nothing (no checkpoint, log or options), and
  /// returns the time per phase over the last `steps`. With `trace_path`, LibTorch's profiler records the op-level
  /// trace of `trace_steps` more steps there (chrome://tracing format).
  StepProfile benchmark(int warmup, int steps, const std::string& trace_path = "", int trace_steps = 3);
  /// The validations run() would make at its next epoch end, of the weights as they are (--init's, --resume's), without
  /// training or writing anything: the log's "val" record (with "selection_loss" when val_min_gap) and "val_short".
  std::vector<nlohmann::json> validate_only();

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace hdmnet::train
