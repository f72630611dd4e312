// Internal to hdmnet_train: the trainer's state (Trainer::State), declared here and defined by what it does: a
// training step (trainer_step.cpp), checkpoints and the log (trainer_checkpoint.cpp), validation
// (trainer_validation.cpp); trainer.cpp builds it and runs the epochs.
#pragma once

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>

#include "hdmnet/core/error.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/random.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/losses.h"
#include "hdmnet/model/runtime.h"
#include "hdmnet/train/trainer.h"
#include "hdmnet/train/training_curves.h"

namespace hdmnet::train {

namespace trainer_detail {

// Cuts `path` after its last newline (nothing when it ends in one or does not exist). Reads back from the end only
// as far as that newline: a long run's log is not read whole at each resume.
void cut_partial_last_line(const std::string& path);

struct Batch {
  torch::Tensor source, target;  // [B, N, 3]
  torch::Tensor R, t;            // [B, 3, 3], [B, 3]
  std::vector<std::string> ids;
};

torch::Tensor cloud_tensor(const PointCloud& c);

// The paper's augmentation (docs/design/model.md "Training stages"): the source rotated about its origin by a random
// yaw (and small pitch / roll); the ground truth follows: p' = A p, so T' = T A^-1. Drawn from (seed, epoch, pair) so
// that a resumed run repeats it.
// Our addition (--augment-reverse): with probability 1/2 the pair is registered the other way round (source and
// target swapped, T inverted). Pair lists run one way (i -> i + gap: the target lies ahead), and a network trained
// on them learns that direction as a prior (t ~ (-gap x speed, 0, 0)) instead of matching, and then fails on pairs
// listed the other way, such as ../shared/data/kitti00's.
void augment(PairSample& s, const TrainOptions& o, int epoch);

// n pairs spread evenly over the list (the list runs sequence by sequence: its first n pairs would all come from the
// first validation sequence, e.g. one highway, and select checkpoints for that scene alone).
std::vector<ScanPair> evenly_spaced(const std::vector<ScanPair>& pairs, std::size_t n);

Batch make_batch(std::vector<PairSample>& samples, const torch::Device& device);

Transform to_transform(const torch::Tensor& R, const torch::Tensor& t);

}  // namespace trainer_detail

using model::HDMNet;
using model::HDMNetOutput;
using trainer_detail::Batch;

struct Trainer::State {
  TrainOptions o;
  std::unique_ptr<Distributed> dist;
  bool is_root = true;
  torch::Device device{torch::kCPU};
  HDMNet net{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer;
  std::vector<torch::Tensor> trainable;
  std::unique_ptr<PairLoader> train_loader;
  std::unique_ptr<PairLoader> val_loader;        // null without validation data
  std::unique_ptr<PairLoader> val_short_loader;  // the shorter spacings' validation (val_min_gap); may be null
  double val_weight = 1;                         // of val_loader's loss in the selection loss (val_min_gap)
  nlohmann::json selection_changed_from;         // set on a resume that validates otherwise than the run did
  // Position (what --resume restores).
  int epoch = 0;
  std::size_t position = 0;  // samples of this rank already consumed in `epoch`
  int64_t step = 0;
  double best_val_loss = std::numeric_limits<double>::infinity();
  std::ofstream log;
  TrainingCurves curves;
  std::vector<torch::Tensor> buffers;  // BatchNorm statistics, broadcast from rank 0 before each step

  void log_line(const nlohmann::json& j);

  double lr_for_epoch(int e) const;

  void set_lr(double lr);

  // Our addition (--train-detector): in stage full the detector learns too, from the registration loss through its
  // keypoints and from its own chamfer loss, which pulls each keypoint towards a counterpart in the other scan
  // (keypoint repeatability: the coarse layer can only match keypoints that repeat).
  bool detector_learns() const { return o.stage == Stage::kFull && o.train_detector; }
  /// Whether the parameter (by its name in the network) learns in this run: TrainOptions::fine_layers_only keeps
  /// everything but the fine layers.
  bool learns_with_fine_layers_only(const std::string& name) const {
    return !o.fine_layers_only || name.rfind("fine", 0) == 0;
  }
  /// The axes the network trains in (checkpoint metadata "sensor_axes"): KITTI's when the scans are turned into them
  /// (--sensor-mounting), else the data's own.
  std::string sensor_axes() const;
  /// The mounting of the training sensor's own scans (checkpoint metadata "sensor_mounting", what `register
  /// --sensor` gives scans of it): --sensor-mounting when given, else the data's own axes.
  std::string scan_mounting() const;
  /// The simulated training data's sensor (checkpoint metadata "sensor"; simulated_sensor), null for real data.
  nlohmann::json training_sensor;

  // Which modules learn in this stage, and in which mode they run.
  void set_modes();

  torch::Tensor loss_of(const Batch& b, HDMNetOutput* out_full, PhaseClock* clock = nullptr);

  // Up to batch_size samples of the epoch, augmented, while the epoch has fewer than `per_epoch` consumed.
  std::vector<PairSample> next_samples(std::size_t per_epoch);

  struct StepResult {
    double loss = 0, grad_norm = 0;
  };
  // One optimisation step on a batch; `clock`, when given, takes the time of each phase.
  StepResult train_step(std::vector<PairSample>& samples, PhaseClock* clock = nullptr);

  torch::Tensor descriptor_loss(const model::PyramidOutput& s, const model::PyramidOutput& t, const Batch& b,
                                const model::PyramidNeighbours* neighbours = nullptr);

  void save(const std::string& name);

  // What best_val_loss measures (the validation pairs and the loss's terms): a resumed run that validates otherwise
  // must not compare its losses with the old.
  nlohmann::json selection() const;

  EpochValidation validate(PairLoader* loader);

  struct Validations {
    EpochValidation main;  // at `gap`
    double selection_loss = NAN;
    std::vector<nlohmann::json> records;  // the log's "val" and (with val_min_gap) "val_short" records
  };
  // The epoch end's validations. "val" keeps the spacing `gap` alone (comparable across a run's history); with
  // val_min_gap the shorter spacings follow as "val_short", and best.pt is chosen on their weighted losses.
  Validations validations(double elapsed_s);

  // Building the trainer (its constructor, in order).
  /// Weights, position, best validation loss and curves from the run's last.pt; its optimizer state and what its
  /// best_val_loss measured (trainer_checkpoint.cpp).
  void resume_from(const std::string& last, torch::serialize::InputArchive& optimizer_state,
                   nlohmann::json& resumed_selection);
  /// On resume: refuses a command whose learning rate, loss or augmentation differ from those the run went on with
  /// (its last resume's options in train_log.jsonl, else options.json), which would change the run without a word.
  void check_resumed_options() const;
  /// Weights from --init (the switches given applied, new layers fresh) or fresh, at the sampling asked for.
  void init_weights();
  /// What learns in this stage, and Adam over it (with the resumed run's state).
  void make_optimizer(const std::string& last, torch::serialize::InputArchive& optimizer_state);
  /// The validation loaders (trainer_validation.cpp).
  void make_validation_loaders(const LoaderOptions& lo);
  /// On resume: best.pt is chosen afresh when the run validated otherwise (or when asked).
  void compare_selection(nlohmann::json resumed_selection);

  // Running (Trainer::run).
  /// options.json (kept on resume), the log opened for appending, a resume and a changed selection logged.
  void open_run();
  /// Why the run stops after this step, the same on every rank: "interrupted", "max_hours", "max_steps" or "".
  std::string stop_reason_after_step(int64_t steps_this_run, SteadyClock::time_point t_start);
  /// Epoch end: validate, keep the best (best.pt), checkpoint (last.pt), the curves.
  void end_epoch(double elapsed_s);
  /// Data parallel: rank 0's parameters against every rank's, logged.
  void compare_replicas();
};

}  // namespace hdmnet::train
