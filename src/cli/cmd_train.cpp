// hdmnet train: the three training stages of docs/design/model.md "Training stages", on one process or several
// (torchrun variables).
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/runtime.h"
#ifndef HDMNET_TRAIN_ONLY
#include "hdmnet/sim/sensor.h"
#endif
#include "hdmnet/train/trainer.h"

namespace hdmnet::cli {

namespace {
std::atomic<int> g_stop_signal{0};  // the signal that asked the run to stop; 0: none (the main thread polls it)
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler may only touch lock-free atomics");

void request_stop(int sig) { g_stop_signal.store(sig); }

// While alive, SIGINT and SIGTERM ask the trainer to checkpoint and stop (TrainOptions::stop_requested) instead of
// ending the process and the steps since the last checkpoint; the previous handlers come back afterwards. A signal
// the process was started ignoring stays ignored (a shell script's background jobs ignore SIGINT:
// scripts/two_ranks.sh passes Ctrl-C on to its ranks as SIGTERM).
class StopOnSignals {
 public:
  StopOnSignals() {
    install(SIGINT, previous_int_);
    install(SIGTERM, previous_term_);
  }
  ~StopOnSignals() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
  }
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

 private:
  static void install(int sig, struct sigaction& previous) {
    sigaction(sig, nullptr, &previous);
    if (previous.sa_handler == SIG_IGN) return;
    struct sigaction action {};
    action.sa_handler = request_stop;
    // Blocking reads (the loader, Gloo) go on, the trainer polls after each step. A second Ctrl-C ends the process;
    // SIGTERM does not (a scheduler may send it to the whole process group and again through scripts/two_ranks.sh).
    action.sa_flags = SA_RESTART | (sig == SIGINT ? SA_RESETHAND : 0);
    sigemptyset(&action.sa_mask);
    sigaction(sig, &action, nullptr);
  }
  struct sigaction previous_int_ {
  }, previous_term_{};
};

struct TrainArgs {
  train::TrainOptions o;
  std::string stage = "full", dataset = "kitti", root, val_root, pairs_dir, preset = "small";
  std::string nuscenes_version = "v1.0-trainval";
  std::string train_sequences = "00-05", val_sequences = "06-07";
  int gap = 0, min_gap = 0, val_min_gap = 0, threads = 0, num_points = 0, benchmark = 0, benchmark_warmup = 3;
  std::vector<int> keypoints;
  std::string profile_trace, sensor;
  double cache_gib = 4, gap_share = 0;
  bool no_dm = false, no_std = false, no_fs = false, no_mask = false, hregnet = false, validate_only = false;
};

// The data: what to train and validate on, and how it is read.
void add_data_options(CLI::App* sub, TrainArgs& a) {
  sub->add_option("--stage", a.stage, "detector (1a), descriptor (1b) or full (2)")->capture_default_str();
  sub->add_option("--dataset", a.dataset, "kitti or nuscenes (layout of --root)")->capture_default_str();
  sub->add_option("--root", a.root, "Dataset root (KITTI odometry layout, real or simulated)")->required();
  sub->add_option("--val-root", a.val_root, "Validation dataset root (default: --root)");
  sub->add_option("--pairs-dir", a.pairs_dir, "HRegNet pair lists instead of pairs from the poses");
  sub->add_option("--nuscenes-version", a.nuscenes_version, "nuScenes tables folder (simulated: v1.0-sim)")
      ->capture_default_str();
  sub->add_option("--sensor-mounting", a.o.sensor_mounting,
                  "The scans' mounting (kitti, nuscenes): train in KITTI's axes, turning the scans (default: the "
                  "data's own axes)");
#ifndef HDMNET_TRAIN_ONLY
  sub->add_option("--sensor", a.sensor,
                  "The sensor of real training scans, which the checkpoints record (a built-in profile's name or a "
                  "profile FILE.json; default: the simulated data's own, none for real data)");
#endif
  sub->add_option("--train-sequences", a.train_sequences, "e.g. 00-05")->capture_default_str();
  sub->add_option("--val-sequences", a.val_sequences, "e.g. 06-07; 'none' to skip validation")->capture_default_str();
  sub->add_option("--gap", a.gap, "Frames between source and target (0: 10 KITTI, 2 nuScenes)");
  sub->add_option("--min-gap", a.min_gap,
                  "Training pairs at every spacing from this to --gap (varied spacing; validation keeps --gap, see "
                  "--val-min-gap)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--gap-share", a.gap_share,
                  "With --min-gap: the share of training pairs at --gap itself (0: each spacing equally)")
      ->check(CLI::Range(0.0, 0.99));
  sub->add_option("--val-min-gap", a.val_min_gap,
                  "Also validate on pairs this to --gap - 1 apart; best.pt is chosen on both validations, weighted "
                  "as the training pairs")
      ->check(CLI::PositiveNumber);
}

// The run folder, the network's size and where its weights start.
void add_model_options(CLI::App* sub, TrainArgs& a) {
  sub->add_option("--out", a.o.out_dir,
                  "Run folder: last.pt, best.pt, train_log.jsonl, curves.png (required unless "
                  "--benchmark)");
  sub->add_option("--preset", a.preset, "Model configuration: small (trainable on a 2-core CPU) or paper")
      ->capture_default_str();
  sub->add_option("--num-points", a.num_points, "Points per cloud instead of the preset's or --init's (e.g. 16384)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--keypoints", a.keypoints,
                  "Keypoints of layers 1,2,3 instead of the preset's or --init's (e.g. 1024,512,256)")
      ->delimiter(',')
      ->expected(3);
  sub->add_option("--init", a.o.init_checkpoint, "The previous stage's checkpoint (its options are used)");
  sub->add_flag("--resume", a.o.resume, "Continue OUT/last.pt exactly where it stopped");
  sub->add_flag("--choose-best-afresh", a.o.choose_best_afresh,
                "With --resume: forget the run's best validation loss, so that best.pt is chosen from the next "
                "validation on (for validation pairs changed in a way the run cannot see; a changed --val-sequences, "
                "--max-val-pairs or --val-min-gap is seen)")
      ->needs("--resume");
}

// The schedule and the losses.
void add_optimisation_options(CLI::App* sub, TrainArgs& a) {
  sub->add_option("--epochs", a.o.epochs)->capture_default_str();
  sub->add_option("--batch-size", a.o.batch_size, "Pairs per step (per process)")->capture_default_str();
  sub->add_option("--lr", a.o.lr, "Adam learning rate")->capture_default_str();
  sub->add_option("--lr-step-epochs", a.o.lr_step_epochs, "StepLR period (epochs)")->capture_default_str();
  sub->add_option("--lr-gamma", a.o.lr_gamma, "StepLR factor")->capture_default_str();
  sub->add_option("--alpha", a.o.alpha, "Rotation weight of the registration loss (1.8 KITTI, 2.1 nuScenes)")
      ->capture_default_str();
  sub->add_option("--matching-temperature", a.o.matching_temperature, "T of the descriptor stage's matching loss")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option(
         "--descriptor-loss", a.o.descriptor_loss,
         "matching (the paper's) or nce (contrastive: cross-entropy of the true counterpart; docs/guide/training.md)")
      ->check(CLI::IsMember({"matching", "nce"}))
      ->capture_default_str();
  sub->add_option("--full-matching-weight", a.o.full_matching_weight,
                  "Stage full: add this times the matching loss to the registration loss (0 = spec)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--train-detector", a.o.train_detector,
                "Stage full: the detector learns too, with its chamfer loss added (the paper freezes it)");
  sub->add_option("--detector-loss-weight", a.o.detector_loss_weight, "Weight of that chamfer loss")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--coarse-position-weight", a.o.coarse_position_weight,
                  "Stage full: add this times the coarse correspondences' capped errors (0 = spec)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--coarse-confidence-weight", a.o.coarse_confidence_weight,
                  "Stage full: add this times the coarse confidences' cross-entropy against within 1 m (0 = spec)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--fine-layers-only", a.o.fine_layers_only,
                "Stage full: only the fine layers (2 and 1) learn, from the registration loss; the pyramid and the "
                "coarse layer keep the start's weights");
  sub->add_option("--grad-clip", a.o.grad_clip_norm, "Gradient-norm clip (0 = off)")->capture_default_str();
  sub->add_flag("--freeze-bn", a.o.freeze_batch_norm, "BatchNorm on running statistics");
}

// Augmentation, threads, checkpoints, limits and the benchmark.
void add_run_options(CLI::App* sub, TrainArgs& a) {
  sub->add_option("--seed", a.o.seed)->capture_default_str();
  sub->add_option("--checkpoint-every", a.o.checkpoint_every_steps, "Steps between checkpoints")->capture_default_str();
  sub->add_option("--log-every", a.o.log_every_steps, "Steps between log lines")->capture_default_str();
  sub->add_option("--augment-yaw-deg", a.o.augment_yaw_deg, "Source yaw augmentation +-deg (0 = off)")
      ->capture_default_str();
  sub->add_option("--augment-tilt-deg", a.o.augment_tilt_deg, "Source pitch/roll augmentation +-deg")
      ->capture_default_str();
  sub->add_option("--device", a.o.device, "cpu, cuda or cuda:N (network and batches; loading stays on the CPU)")
      ->capture_default_str();
  sub->add_flag("--augment-reverse", a.o.augment_reverse,
                "Register half the pairs the other way round (removes the pair list's direction as a prior)");
  sub->add_option("--threads", a.threads, "LibTorch threads (0 = all cores)")->capture_default_str();
  sub->add_option("--loader-threads", a.o.loader_threads, "Data-loading threads")->capture_default_str();
  sub->add_option("--cache-gib", a.cache_gib, "Keep voxelised scans in memory up to this size (0 = read every time)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--benchmark", a.benchmark,
                  "Time this many training steps by phase (after --benchmark-warmup), print the table, write nothing")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--benchmark-warmup", a.benchmark_warmup, "Steps before the timed ones")->capture_default_str();
  sub->add_flag("--validate-only", a.validate_only,
                "Validate --init's (or --resume's) weights as a run would at its next epoch end, print the records "
                "(JSON lines), train and write nothing");
  sub->add_option("--profile-trace", a.profile_trace,
                  "With --benchmark: LibTorch's op-level trace of 3 more steps (chrome://tracing JSON)");
  sub->add_option("--max-steps-per-epoch", a.o.max_steps_per_epoch, "0 = whole epochs")->capture_default_str();
  sub->add_option("--max-val-pairs", a.o.max_val_pairs, "0 = every validation pair, else N spread evenly")
      ->capture_default_str();
  sub->add_flag("--val-both-directions", a.o.val_both_directions,
                "Validate on each pair and on its reverse (--max-val-pairs pairs, then their reverses)");
  sub->add_option("--max-steps", a.o.max_total_steps, "Stop after this many steps (checkpointed); 0 = no limit");
  sub->add_option("--max-hours", a.o.max_hours, "Stop after this wall time (checkpointed); 0 = no limit");
}

// Table 2's ablations and HRegNet's coarse layer.
void add_ablation_flags(CLI::App* sub, TrainArgs& a) {
  sub->add_flag("--no-double-matching", a.no_dm, "Ablation: one soft matching");
  sub->add_flag("--no-sparse-to-denser", a.no_std, "Ablation: stage 2 over the updated points only");
  sub->add_flag("--no-feature-similarity", a.no_fs, "Ablation: without eq. 2-3");
  sub->add_flag("--no-mask", a.no_mask, "Ablation: fine layers without the hierarchical mask");
  sub->add_flag("--hregnet", a.hregnet, "HRegNet's coarse layer (bilateral + neighbourhood consensus)");
}

// The trainer's options from the command line.
train::TrainOptions train_options(const TrainArgs& a) {
  train::TrainOptions o = a.o;
  o.stage = train::parse_stage(a.stage);
  o.model = model::HDMNetOptions::preset(a.preset);
  o.num_points = a.num_points;
  o.keypoints = a.keypoints;
  o.cache_bytes = static_cast<std::size_t>(a.cache_gib * (1ull << 30));
#ifndef HDMNET_TRAIN_ONLY
  if (!a.sensor.empty()) o.sensor = sim::sensor_record(sim::sensor_by_name(a.sensor));
#endif
  if (a.benchmark == 0 && !a.validate_only && o.out_dir.empty()) throw Error("train: --out is required");
  if (a.validate_only && o.init_checkpoint.empty() && !o.resume)
    throw Error("train: --validate-only validates a checkpoint: give --init (or --resume with --out)");
  // Only the switches given: with --init the checkpoint's own architecture is kept otherwise.
  if (a.no_dm) o.architecture.double_matching = false;
  if (a.no_std) o.architecture.sparse_to_denser = false;
  if (a.no_fs) o.architecture.feature_similarity = false;
  if (a.no_mask) o.architecture.mask = false;
  if (a.hregnet) o.architecture.hregnet_mode = true;
  auto spec = [&](const std::string& root, const std::string& sequences) {
    DatasetSpec d;
    d.format = parse_dataset_format(a.dataset);
    d.root = root;
    if (d.format == DatasetFormat::kKitti) d.sequences = io::parse_sequence_list(sequences);
    d.pair_lists = a.pairs_dir;
    d.nuscenes_version = a.nuscenes_version;
    d.gap = a.gap;
    return d;
  };
  o.train_data = spec(a.root, a.train_sequences);
  o.train_data.min_gap = a.min_gap;
  o.train_data.gap_share = a.gap_share;
  o.val_min_gap = a.val_min_gap;
  if (a.val_sequences != "none") o.val_data = spec(a.val_root.empty() ? a.root : a.val_root, a.val_sequences);
  return o;
}

// Trains (or validates, or benchmarks) as the command line says; 75 when the run stopped before its end.
int run_train(const TrainArgs& a) {
  configure_libraries(a.threads);
  train::TrainOptions o = train_options(a);
  o.stop_requested = [] { return g_stop_signal.load() != 0; };
  train::Trainer trainer(o, train::Distributed::from_variables(std::getenv));
  if (a.validate_only) {
    for (const auto& record : trainer.validate_only()) std::printf("%s\n", record.dump().c_str());
    return 0;
  }
  if (a.benchmark > 0) {
    const auto p = trainer.benchmark(a.benchmark_warmup, a.benchmark, a.profile_trace);
    std::printf("%s", p.to_markdown().c_str());
    std::printf("%s\n", p.to_json().dump().c_str());
    return 0;
  }
  const bool finished = [&] {
    const StopOnSignals signals;  // Ctrl-C / SIGTERM: checkpoint after the current step, then stop
    return trainer.run();
  }();
  std::printf("training run in %s (last.pt, best.pt, train_log.jsonl, curves.png)\n", o.out_dir.c_str());
  if (!finished && g_stop_signal.load() != 0)
    std::printf("interrupted (%s): checkpointed after the step it arrived in\n", strsignal(g_stop_signal.load()));
  if (!finished) {
    std::printf("stopped before the last epoch: continue with the same command and --resume\n");
    return 75;  // EX_TEMPFAIL: scripts tell an interrupted run from a finished one
  }
  return 0;
}

}  // namespace

Command add_train_command(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* sub = app.add_subcommand("train",
                                     "Train HDMNet (stages: detector, descriptor, full); distributed when "
                                     "WORLD_SIZE/RANK/MASTER_ADDR/MASTER_PORT are set");
  add_data_options(sub, *a);
  add_model_options(sub, *a);
  add_optimisation_options(sub, *a);
  add_run_options(sub, *a);
  add_ablation_flags(sub, *a);
  return {sub, [a] { return run_train(*a); }};
}

}  // namespace hdmnet::cli
