#include "hdmnet/train/trainer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/csrc/autograd/profiler_legacy.h>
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
#include "hdmnet/train/training_curves.h"
#include "trainer_state.h"

namespace hdmnet::train {

namespace fs = std::filesystem;

using namespace trainer_detail;

Trainer::Trainer(TrainOptions options, std::unique_ptr<Distributed> distributed) : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.o = std::move(options);
  s.dist = std::move(distributed);
  s.is_root = !s.dist || s.dist->rank() == 0;
  if (s.o.batch_size <= 0) throw Error("train: batch size must be positive");
  if (s.o.descriptor_loss != "matching" && s.o.descriptor_loss != "nce")
    throw Error("train: `descriptor_loss` must be matching or nce, got '" + s.o.descriptor_loss + "'");
  if (s.o.fine_layers_only && s.o.stage != Stage::kFull)
    throw Error("train: `fine_layers_only` is for stage full (the fine layers learn only there)");
  if (s.o.fine_layers_only && s.o.init_checkpoint.empty() && !s.o.resume)
    throw Error(
        "train: `fine_layers_only` keeps the pyramid and the coarse layer as they start: give `init_checkpoint`");
  if (s.o.fine_layers_only &&
      (s.o.train_detector || s.o.coarse_position_weight > 0 || s.o.coarse_confidence_weight > 0))
    throw Error(
        "train: `fine_layers_only` keeps the detector and the coarse layer as they are: drop `train_detector` "
        "and the coarse weights");
  // Fresh weights (a new model, the layers --init lacks) are drawn from LibTorch's generator seeded with the run's
  // seed, while the trainer is built; no step draws from it (the loader and the augmentations have their own).
  const model::ScopedTorchSeed torch_seed(s.o.seed);
  try {
    s.device = torch::Device(s.o.device);
  } catch (const c10::Error&) {
    throw Error("train: unknown device '" + s.o.device + "' (expected cpu, cuda or cuda:N)");
  }
  if (s.device.is_cuda() && !torch::cuda::is_available())
    throw Error("train: `device` " + s.o.device + " but this LibTorch sees no CUDA device");

  const std::string last = (fs::path(s.o.out_dir) / "last.pt").string();
  if (s.o.resume && !fs::exists(last)) throw FileError(last, "`resume`: no checkpoint to resume from");
  if (!s.o.resume && s.is_root && !s.o.out_dir.empty() && fs::exists(last))
    throw FileError(last, "the output folder already holds a run: pass `resume` to continue it, or another `out_dir`");
  if (!s.o.resume && !s.o.init_checkpoint.empty() && s.o.stage == Stage::kDetector)
    throw Error("train: stage detector starts from scratch; `init_checkpoint` is for the descriptor and full stages");

  // Weights: from the run being resumed, from the previous stage, or fresh.
  torch::serialize::InputArchive optimizer_state;
  nlohmann::json resumed_selection;  // what the resumed run's best_val_loss measured
  if (s.o.resume) {
    s.check_resumed_options();
    s.resume_from(last, optimizer_state, resumed_selection);
  } else {
    s.init_weights();
  }
  s.o.model = s.net->options();

  s.make_optimizer(last, optimizer_state);

  for (auto& b : s.net->buffers()) s.buffers.push_back(b);
  // Every rank starts from rank 0's weights.
  if (s.dist) {
    std::vector<torch::Tensor> all;
    for (auto& p : s.net->parameters()) all.push_back(p);
    for (auto& b : s.net->buffers()) all.push_back(b);
    torch::NoGradGuard g;
    s.dist->broadcast_from_rank0(all);
  }

  LoaderOptions lo;
  lo.preprocess.voxel_size_m = s.o.model.voxel_size_m;
  lo.preprocess.num_points = static_cast<std::size_t>(s.o.model.num_points);
  lo.num_threads = s.o.loader_threads;
  lo.rank = s.dist ? s.dist->rank() : 0;
  lo.world_size = s.dist ? s.dist->world_size() : 1;
  lo.cache_bytes = s.o.cache_bytes;
  if (!s.o.sensor_mounting.empty()) lo.T_network_sensor = model::sensor_mounting(s.o.sensor_mounting);
  s.make_validation_loaders(lo);
  s.training_sensor = s.o.sensor.is_null() ? simulated_sensor(s.o.train_data) : s.o.sensor;
  if (s.o.choose_best_afresh && !s.o.resume) throw Error("train: `choose_best_afresh` needs `resume`");
  if (s.o.resume) s.compare_selection(std::move(resumed_selection));
  lo.prefetch = static_cast<std::size_t>(std::max(4, 2 * s.o.batch_size));
  lo.shuffle = true;
  lo.seed = s.o.seed;
  s.train_loader = std::make_unique<PairLoader>(load_scan_pairs(s.o.train_data), lo);
}

Trainer::~Trainer() = default;

StepProfile Trainer::benchmark(int warmup, int steps, const std::string& trace_path, int trace_steps) {
  State& s = *s_;
  if (steps <= 0) throw Error("train: `benchmark` needs a positive number of steps");
  s.set_modes();
  s.set_lr(s.lr_for_epoch(s.epoch));
  const std::size_t per_epoch = s.train_loader->samples_per_epoch();
  s.train_loader->start_epoch(s.epoch, s.position);
  PhaseClock clock;
  auto one_step = [&](PhaseClock* c) {
    auto samples = s.next_samples(per_epoch);
    if (samples.size() < static_cast<std::size_t>(s.o.batch_size)) {  // epoch end: the next epoch, as run() does
      s.position = 0;
      s.train_loader->start_epoch(++s.epoch);
      samples = s.next_samples(per_epoch);
    }
    if (samples.empty()) throw Error("train: `benchmark`: the training set has no pairs");
    if (c) c->mark("load");
    s.train_step(samples, c);
    s.position += samples.size();
    ++s.step;
  };
  for (int i = 0; i < warmup; ++i) one_step(nullptr);
  clock.restart();
  const auto t0 = SteadyClock::now();
  for (int i = 0; i < steps; ++i) one_step(&clock);
  const double total = seconds_since(t0);
  if (!trace_path.empty()) {
    torch::autograd::profiler::RecordProfile guard(trace_path);
    for (int i = 0; i < trace_steps; ++i) one_step(nullptr);
  }
  StepProfile p;
  p.steps = steps;
  p.batch_size = s.o.batch_size;
  p.seconds_per_step = total / steps;
  p.pairs_per_s = steps * s.o.batch_size * (s.dist ? s.dist->world_size() : 1) / total;
  for (const auto& [name, secs] : clock.seconds()) p.phases.emplace_back(name, secs / steps);
  return p;
}

std::vector<nlohmann::json> Trainer::validate_only() {
  State& s = *s_;
  if (!s.val_loader) throw Error("train: `validate_only` needs validation pairs (`val_data`)");
  return s.validations(0).records;
}

bool Trainer::run() {
  State& s = *s_;
  if (s.o.out_dir.empty()) throw Error("train: `out_dir` is required");
  if (s.is_root) s.open_run();
  const auto t_start = SteadyClock::now();
  const std::size_t per_epoch = s.o.max_steps_per_epoch > 0
                                    ? std::min(s.train_loader->samples_per_epoch(),
                                               static_cast<std::size_t>(s.o.max_steps_per_epoch) * s.o.batch_size)
                                    : s.train_loader->samples_per_epoch();
  const std::size_t steps_per_epoch = (per_epoch + s.o.batch_size - 1) / s.o.batch_size;
  const std::size_t total_steps = steps_per_epoch * static_cast<std::size_t>(s.o.epochs);
  // A resumed run's steps so far count towards the total, not towards the rate.
  const std::size_t resumed_steps =
      static_cast<std::size_t>(s.epoch) * steps_per_epoch + (s.position + s.o.batch_size - 1) / s.o.batch_size;
  // --max-steps ends this run early: the bar (and its ETA) runs to where it stops.
  const std::size_t bar_steps =
      s.o.max_total_steps > 0 ? std::min(total_steps, resumed_steps + static_cast<std::size_t>(s.o.max_total_steps))
                              : total_steps;
  ProgressBar bar(std::string("train ") + stage_name(s.o.stage), bar_steps, 10.0, resumed_steps);
  int64_t steps_this_run = 0;
  std::string stop_reason;  // why the run stopped early (max_steps, max_hours or interrupted); empty: it did not

  while (s.epoch < s.o.epochs && stop_reason.empty()) {
    s.set_lr(s.lr_for_epoch(s.epoch));
    s.set_modes();
    s.train_loader->start_epoch(s.epoch, s.position);
    double window_loss = 0;
    int window_n = 0;
    auto t_window = SteadyClock::now();
    while (s.position < per_epoch) {
      auto samples = s.next_samples(per_epoch);
      if (samples.empty()) break;
      const State::StepResult r = s.train_step(samples);
      const double grad_norm = r.grad_norm;
      s.position += samples.size();
      ++s.step;
      ++steps_this_run;
      const double l = r.loss;
      window_loss += l;
      ++window_n;
      char status[160];
      std::snprintf(status, sizeof status, "epoch %d loss %.4f lr %.2g", s.epoch, l, s.lr_for_epoch(s.epoch));
      bar.update(
          static_cast<std::size_t>(s.epoch) * steps_per_epoch + (s.position + s.o.batch_size - 1) / s.o.batch_size,
          status);
      if (s.step % s.o.log_every_steps == 0) {
        const double secs = seconds_since(t_window);
        const double pairs_per_s = window_n * s.o.batch_size * (s.dist ? s.dist->world_size() : 1) / secs;
        s.log_line({{"type", "train"},
                    {"step", s.step},
                    {"epoch", s.epoch},
                    {"loss", window_loss / window_n},
                    {"lr", s.lr_for_epoch(s.epoch)},
                    {"grad_norm", grad_norm},
                    {"pairs_per_s", pairs_per_s},
                    {"elapsed_s", seconds_since(t_start)}});
        s.curves.add_train(s.step, window_loss / window_n);
        window_loss = 0;
        window_n = 0;
        t_window = SteadyClock::now();
      }
      if (s.o.checkpoint_every_steps > 0 && s.step % s.o.checkpoint_every_steps == 0) s.save("last.pt");
      stop_reason = s.stop_reason_after_step(steps_this_run, t_start);
      if (!stop_reason.empty()) break;
    }
    if (!stop_reason.empty()) break;
    s.end_epoch(seconds_since(t_start));
  }
  const bool stopped_early = !stop_reason.empty();
  if (stopped_early) {
    s.save("last.pt");
    if (s.is_root) s.curves.write_png((fs::path(s.o.out_dir) / "curves.png").string());
  }
  bar.finish();
  if (s.dist) s.compare_replicas();
  s.log_line({{"type", "end"},
              {"step", s.step},
              {"epoch", s.epoch},
              {"stopped_early", stopped_early},
              {"stop_reason", stop_reason},
              {"elapsed_s", seconds_since(t_start)}});
  return !stopped_early;
}

}  // namespace hdmnet::train
