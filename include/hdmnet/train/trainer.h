// Training of HDMNet (HDMNET_SPEC.md s5): the three stages, Adam + StepLR, validation every epoch, atomic
// checkpoints with exact resume, JSONL log and curve plots, data-parallel over c10d Gloo.
#pragma once

#include <array>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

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

struct TrainOptions {
  Stage stage = Stage::kFull;
  model::HDMNetOptions model = model::HDMNetOptions::small();
  std::string init_checkpoint;  ///< the previous stage's checkpoint (its options replace `model`)
  DatasetSpec train_data, val_data;
  std::string out_dir;

  int epochs = 20;
  int batch_size = 4;             ///< pairs per step on each rank
  double lr = 1e-3;               ///< spec s5: the paper's 0.0095 may be a typo; HRegNet uses 1e-3
  int lr_step_epochs = 10;        ///< StepLR: lr * gamma every this many epochs
  double lr_gamma = 0.5;
  double alpha = 1.8;             ///< rotation weight of the registration loss (1.8 KITTI, 2.1 nuScenes)
  /// Temperature T of the matching loss (spec s5: 0.1). Smaller T sharpens the soft assignment early in training.
  double matching_temperature = 0.1;
  /// Stage full only: weight of the matching loss added to the registration loss (spec s5: 0, registration alone).
  /// A positive weight keeps training the descriptors on their own signal while the matching layers learn.
  double full_matching_weight = 0.0;
  /// The descriptor objective: "matching" (spec s5) or "nce" (model::contrastive_descriptor_loss, our addition).
  std::string descriptor_loss = "matching";
  double grad_clip_norm = 10.0;   ///< 0 = no clipping
  bool freeze_batch_norm = false; ///< BatchNorm uses its running statistics (makes DDP equal a combined batch)
  uint64_t seed = 0;
  int checkpoint_every_steps = 50;
  int log_every_steps = 10;
  bool resume = false;            ///< continue from OUT/last.pt exactly where it stopped
  double augment_yaw_deg = 45.0;  ///< source rotated by a uniform yaw in +-this (spec s5); 0 = off
  double augment_tilt_deg = 1.0;  ///< and pitch / roll in +-this
  bool augment_reverse = false;   ///< swap source and target of half the pairs (our addition; docs/training.md)
  int loader_threads = 2;
  /// LibTorch device of the network and batches ("cpu", "cuda", "cuda:1"); data loading stays on the CPU.
  std::string device = "cpu";
  int max_steps_per_epoch = 0;    ///< 0 = the whole epoch
  int max_val_pairs = 0;          ///< 0 = every validation pair; else this many, spread evenly over the list
  int max_total_steps = 0;        ///< stop (with a checkpoint) after this many steps in this run; 0 = no limit
  double max_hours = 0;           ///< stop (with a checkpoint) after this wall time; 0 = no limit

  nlohmann::json to_json() const;
};

struct EpochValidation {
  double loss = 0;
  double recall = 0, rte_mean_m = 0, rre_mean_deg = 0;
  /// Per layer (1..3): the share of source keypoints whose descriptor-space nearest neighbour is within 1 m of its
  /// true position (model::descriptor_inlier_ratio), averaged over the validation pairs.
  std::array<double, 3> inlier_ratio{};
  std::size_t pairs = 0;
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

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace hdmnet::train
