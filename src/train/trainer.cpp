#include "hdmnet/train/trainer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>

#include "hdmnet/core/atomic_file.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/metrics.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/random.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/losses.h"
#include "hdmnet/model/runtime.h"
#include "hdmnet/train/training_curves.h"

namespace hdmnet::train {

namespace fs = std::filesystem;
using model::HDMNet;
using model::HDMNetOutput;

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

PhaseClock::PhaseClock() : last_(std::chrono::steady_clock::now()) {}

void PhaseClock::restart() { last_ = std::chrono::steady_clock::now(); }

void PhaseClock::mark(const char* phase) {
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - last_).count();
  last_ = now;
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

namespace {

// Cuts `path` after its last newline (nothing when it ends in one or does not exist). Reads back from the end only
// as far as that newline: a long run's log is not read whole at each resume.
void cut_partial_last_line(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return;
  std::streamoff end = in.tellg(), keep = end;
  char c = '\n';
  while (keep > 0) {
    in.seekg(keep - 1);
    in.get(c);
    if (c == '\n') break;
    --keep;
  }
  if (keep == end) return;
  std::error_code ec;
  fs::resize_file(path, static_cast<std::uintmax_t>(keep), ec);
  if (ec) throw FileError(path, "cannot cut off a partial last line: " + ec.message());
}

}  // namespace

namespace {

struct Batch {
  torch::Tensor source, target;  // [B, N, 3]
  torch::Tensor R, t;            // [B, 3, 3], [B, 3]
  std::vector<std::string> ids;
};

torch::Tensor cloud_tensor(const PointCloud& c) {
  return torch::from_blob(const_cast<Eigen::Vector3f*>(c.xyz.data()), {static_cast<int64_t>(c.size()), 3},
                          torch::kFloat)
      .clone();
}

// The paper's augmentation (docs/design/model.md "Training stages"): the source rotated about its origin by a random
// yaw (and small pitch / roll); the ground truth follows: p' = A p, so T' = T A^-1. Drawn from (seed, epoch, pair) so
// that a resumed run repeats it.
// Our addition (--augment-reverse): with probability 1/2 the pair is registered the other way round (source and
// target swapped, T inverted). Pair lists run one way (i -> i + gap: the target lies ahead), and a network trained
// on them learns that direction as a prior (t ~ (-gap x speed, 0, 0)) instead of matching, and then fails on pairs
// listed the other way, such as ../shared/data/kitti00's.
void augment(PairSample& s, const TrainOptions& o, int epoch) {
  if (o.augment_reverse && Rng(pair_seed(o.seed ^ 0x5A5A5A5Aull, epoch, s.pair_index, 3)).uniform(0, 1) < 0.5) {
    std::swap(s.source, s.target);
    s.T_target_source = s.T_target_source.inverse();
  }
  if (o.augment_yaw_deg <= 0 && o.augment_tilt_deg <= 0) return;
  Rng rng(pair_seed(o.seed ^ 0xA5A5A5A5ull, epoch, s.pair_index, 2));
  const double d2r = M_PI / 180.0;
  Transform A = Transform::Identity();
  A.linear() = rotation_from_ypr(rng.uniform(-o.augment_yaw_deg, o.augment_yaw_deg) * d2r,
                                 rng.uniform(-o.augment_tilt_deg, o.augment_tilt_deg) * d2r,
                                 rng.uniform(-o.augment_tilt_deg, o.augment_tilt_deg) * d2r);
  s.source = transformed(s.source, A);
  s.T_target_source = s.T_target_source * A.inverse();
}

// n pairs spread evenly over the list (the list runs sequence by sequence: its first n pairs would all come from the
// first validation sequence, e.g. one highway, and select checkpoints for that scene alone).
std::vector<ScanPair> evenly_spaced(const std::vector<ScanPair>& pairs, std::size_t n) {
  std::vector<ScanPair> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(pairs[i * pairs.size() / n]);
  return out;
}

Batch make_batch(std::vector<PairSample>& samples, const torch::Device& device) {
  Batch b;
  std::vector<torch::Tensor> src, tgt, R, t;
  for (auto& s : samples) {
    src.push_back(cloud_tensor(s.source));
    tgt.push_back(cloud_tensor(s.target));
    Eigen::Matrix<float, 3, 3, Eigen::RowMajor> Rm = s.T_target_source.linear().cast<float>();
    R.push_back(torch::from_blob(Rm.data(), {3, 3}, torch::kFloat).clone());
    const Eigen::Vector3f tv = s.T_target_source.translation().cast<float>();
    t.push_back(torch::tensor({tv.x(), tv.y(), tv.z()}));
    b.ids.push_back(s.id);
  }
  b.source = torch::stack(src).to(device);
  b.target = torch::stack(tgt).to(device);
  b.R = torch::stack(R).to(device);
  b.t = torch::stack(t).to(device);
  return b;
}

Transform to_transform(const torch::Tensor& R, const torch::Tensor& t) {
  const auto Rc = R.to(torch::kDouble).contiguous(), tc = t.to(torch::kDouble).contiguous();
  Transform T = Transform::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = Rc[i][j].item<double>();
    T.translation()(i) = tc[i].item<double>();
  }
  return T;
}

}  // namespace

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

  void log_line(const nlohmann::json& j) {
    if (!is_root) return;
    log << j.dump() << "\n";
    log.flush();
    // A line that did not reach the file (a full disk) stops the run rather than leave a gap in its log.
    if (!log) throw FileError((std::filesystem::path(o.out_dir) / "train_log.jsonl").string(), "cannot append a line");
  }

  double lr_for_epoch(int e) const {
    return o.lr * std::pow(o.lr_gamma, o.lr_step_epochs > 0 ? e / o.lr_step_epochs : 0);
  }

  void set_lr(double lr) {
    for (auto& g : optimizer->param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  }

  // Our addition (--train-detector): in stage full the detector learns too, from the registration loss through its
  // keypoints and from its own chamfer loss, which pulls each keypoint towards a counterpart in the other scan
  // (keypoint repeatability: the coarse layer can only match keypoints that repeat).
  bool detector_learns() const { return o.stage == Stage::kFull && o.train_detector; }
  /// The axes the network trains in (checkpoint metadata "sensor_axes"): KITTI's when the scans are turned into them
  /// (--sensor-mounting), else the data's own.
  std::string sensor_axes() const {
    if (!o.sensor_mounting.empty() || o.train_data.format != DatasetFormat::kNuscenes) return "kitti";
    return "nuscenes";
  }

  // Which modules learn in this stage, and in which mode they run.
  void set_modes() {
    net->train();
    if (o.freeze_batch_norm) {
      for (auto& m : net->modules(/*include_self=*/false))
        if (dynamic_cast<torch::nn::BatchNorm1dImpl*>(m.get())) m->eval();
    }
    if (o.stage != Stage::kDetector && !detector_learns())  // the paper freezes the detector in stages 1b and 2
      for (auto& m : net->pyramid()->named_children())
        if (m.key().rfind("detector", 0) == 0) m.value()->eval();
  }

  torch::Tensor loss_of(const Batch& b, HDMNetOutput* out_full, PhaseClock* clock = nullptr) {
    auto mark = [clock](const char* phase) {
      if (clock) clock->mark(phase);
    };
    torch::Tensor loss;
    // The chamfer and the contrastive losses differentiate the same ground-truth nearest pairs: found once when both
    // run.
    const bool nce = o.descriptor_loss == "nce";
    auto shared_neighbours = [&](const model::PyramidOutput& s, const model::PyramidOutput& t, bool both_run) {
      return both_run ? std::optional(model::ground_truth_neighbours(s, t, b.R, b.t)) : std::nullopt;
    };
    if (o.stage == Stage::kFull) {
      *out_full = net->forward(b.source, b.target, clock ? std::function<void(const char*)>(mark) : nullptr);
      const auto& s = out_full->source;
      const auto& t = out_full->target;
      const auto nn = shared_neighbours(s, t, detector_learns() && nce && o.full_matching_weight > 0);
      const auto* shared = nn ? &*nn : nullptr;
      loss = model::registration_loss(*out_full, b.R, b.t, o.alpha);
      if (o.full_matching_weight > 0) loss = loss + o.full_matching_weight * descriptor_loss(s, t, b, shared);
      if (detector_learns())
        loss = loss + o.detector_loss_weight * model::probabilistic_chamfer_loss(s, t, b.R, b.t, shared);
      if (o.coarse_position_weight > 0 || o.coarse_confidence_weight > 0) {
        const auto c = model::correspondence_loss(out_full->steps[2], b.R, b.t);
        loss = loss + o.coarse_position_weight * c.position + o.coarse_confidence_weight * c.confidence;
      }
    } else {
      std::tie(out_full->source, out_full->target) = net->features(b.source, b.target);
      mark("pyramid");
      const auto& s = out_full->source;
      const auto& t = out_full->target;
      const auto nn = shared_neighbours(s, t, o.stage == Stage::kDescriptor && nce);
      const auto* shared = nn ? &*nn : nullptr;
      loss = model::probabilistic_chamfer_loss(s, t, b.R, b.t, shared);
      if (o.stage == Stage::kDescriptor) loss = loss + descriptor_loss(s, t, b, shared);
    }
    mark("loss");
    return loss;
  }

  // Up to batch_size samples of the epoch, augmented, while the epoch has fewer than `per_epoch` consumed.
  std::vector<PairSample> next_samples(std::size_t per_epoch) {
    std::vector<PairSample> samples;
    while (samples.size() < static_cast<std::size_t>(o.batch_size) && position + samples.size() < per_epoch) {
      auto sample = train_loader->next();
      if (!sample) break;
      augment(*sample, o, epoch);
      samples.push_back(std::move(*sample));
    }
    return samples;
  }

  struct StepResult {
    double loss = 0, grad_norm = 0;
  };
  // One optimisation step on a batch; `clock`, when given, takes the time of each phase.
  StepResult train_step(std::vector<PairSample>& samples, PhaseClock* clock = nullptr) {
    auto mark = [clock](const char* phase) {
      if (clock) clock->mark(phase);
    };
    const Batch b = make_batch(samples, device);
    if (dist) dist->broadcast_from_rank0(buffers);  // BN statistics as rank 0's, as PyTorch DDP does
    mark("batch");
    optimizer->zero_grad();
    HDMNetOutput out;
    auto loss = loss_of(b, &out, clock);
    loss.backward();
    mark("backward");
    if (dist) {
      std::vector<torch::Tensor> grads;
      for (auto& p : trainable)
        if (p.grad().defined()) grads.push_back(p.grad());
      dist->all_reduce_mean(grads);
      mark("all-reduce");
    }
    StepResult r;
    if (o.grad_clip_norm > 0) r.grad_norm = torch::nn::utils::clip_grad_norm_(trainable, o.grad_clip_norm);
    optimizer->step();
    r.loss = loss.item<double>();
    mark("optimizer");
    return r;
  }

  torch::Tensor descriptor_loss(const model::PyramidOutput& s, const model::PyramidOutput& t, const Batch& b,
                                const model::PyramidNeighbours* neighbours = nullptr) {
    if (o.descriptor_loss == "nce")
      return model::contrastive_descriptor_loss(s, t, b.R, b.t, /*radius_m=*/1.0, /*temperature=*/1.0, neighbours);
    return model::matching_loss(s, t, b.R, b.t, {o.matching_temperature});
  }

  void save(const std::string& name) {
    if (!is_root) return;
    nlohmann::json state = {{"epoch", epoch},
                            {"position", position},
                            {"step", step},
                            {"best_val_loss", best_val_loss},
                            {"selection", selection()},
                            {"stage", stage_name(o.stage)},
                            {"sensor_mounting", o.sensor_mounting},
                            {"world_size", dist ? dist->world_size() : 1}};
    nlohmann::json meta = {{"trained", true},
                           {"stage", stage_name(o.stage)},
                           {"step", step},
                           {"epoch", epoch},
                           {"train_data", o.train_data.root},
                           {"seed", o.seed},
                           // The axes of the training scans: what HDMNetRegistration turns other scans into.
                           {"sensor_axes", sensor_axes()}};
    model::save_checkpoint((fs::path(o.out_dir) / name).string(), net, meta, [&](torch::serialize::OutputArchive& a) {
      torch::serialize::OutputArchive opt;
      optimizer->save(opt);
      a.write("optimizer", opt);
      a.write("train_state", c10::IValue(state.dump()));
      a.write("curves", c10::IValue(curves.to_json().dump()));
    });
  }

  // What best_val_loss measures (the validation pairs and the loss's terms): a resumed run that validates otherwise
  // must not compare its losses with the old.
  nlohmann::json selection() const {
    nlohmann::json j = {{"val_min_gap", val_short_loader ? o.val_min_gap : 0},
                        {"val_weight", val_weight},
                        {"val_sequences", o.val_data.sequences},
                        {"max_val_pairs", o.max_val_pairs},
                        {"val_both_directions", o.val_both_directions}};
    if (o.coarse_position_weight > 0) j["coarse_position_weight"] = o.coarse_position_weight;
    if (o.coarse_confidence_weight > 0) j["coarse_confidence_weight"] = o.coarse_confidence_weight;
    return j;
  }

  EpochValidation validate(PairLoader* loader) {
    EpochValidation v;
    if (o.stage != Stage::kFull) {  // no registration before stage 2
      v.recall = v.rte_mean_m = v.rre_mean_deg = NAN;
      v.layer_recall.fill(NAN), v.layer_rte_m.fill(NAN), v.layer_rre_deg.fill(NAN);
    }
    if (!loader) return v;
    net->eval();
    torch::NoGradGuard no_grad;
    loader->start_epoch(0);
    std::array<double, 3> layer_succ{}, layer_rte{}, layer_rre{};  // layer 1's is the result's
    std::array<double, 3> inlier_sum{}, inlier_n{}, repeat_sum{};
    double top5_sum = 0;
    double loss_sum = 0;
    std::size_t n = 0;
    while (auto sample = loader->next()) {
      std::vector<PairSample> one;
      one.push_back(std::move(*sample));
      const Batch b = make_batch(one, device);
      HDMNetOutput out;
      const double l = loss_of(b, &out).item<double>();
      loss_sum += l;
      ++n;
      for (std::size_t layer = 0; layer < 3; ++layer) {
        const auto& S = out.source[layer];
        const auto& T = out.target[layer];
        const double r =
            model::descriptor_inlier_ratio(S.keypoints, S.descriptors, T.keypoints, T.descriptors, b.R, b.t);
        if (!std::isnan(r)) inlier_sum[layer] += r, inlier_n[layer] += 1;
        repeat_sum[layer] += model::keypoint_repeatability(S.keypoints, T.keypoints, b.R, b.t);
      }
      if (o.stage == Stage::kFull) {
        top5_sum += model::confident_inlier_ratio(out.steps[2], b.R, b.t, 5);
        const Transform T_gt = to_transform(b.R[0], b.t[0]);
        // Each layer's own estimate (layer 3 = coarse: where the error is made; layer 1 = the result).
        for (std::size_t l = 0; l < 3; ++l) {
          const PairError e = evaluate_pair(to_transform(out.steps[l].R[0], out.steps[l].t[0]), T_gt);
          if (e.success) layer_succ[l] += 1, layer_rte[l] += e.rte_m, layer_rre[l] += e.rre_deg;
        }
      }
    }
    double total = loss_sum, count = static_cast<double>(n);
    if (dist) {
      total = dist->all_reduce_sum(total);
      count = dist->all_reduce_sum(count);
      for (std::size_t l = 0; l < 3; ++l) {
        layer_succ[l] = dist->all_reduce_sum(layer_succ[l]);
        layer_rte[l] = dist->all_reduce_sum(layer_rte[l]);
        layer_rre[l] = dist->all_reduce_sum(layer_rre[l]);
      }
      for (std::size_t l = 0; l < 3; ++l) {
        inlier_sum[l] = dist->all_reduce_sum(inlier_sum[l]);
        inlier_n[l] = dist->all_reduce_sum(inlier_n[l]);
        repeat_sum[l] = dist->all_reduce_sum(repeat_sum[l]);
      }
      top5_sum = dist->all_reduce_sum(top5_sum);
    }
    for (std::size_t l = 0; l < 3; ++l) v.repeatability[l] = count > 0 ? repeat_sum[l] / count : NAN;
    v.coarse_top5_inlier_ratio = o.stage == Stage::kFull && count > 0 ? top5_sum / count : NAN;
    for (std::size_t l = 0; l < 3; ++l) v.inlier_ratio[l] = inlier_n[l] > 0 ? inlier_sum[l] / inlier_n[l] : NAN;
    v.pairs = static_cast<std::size_t>(count);
    v.loss = count > 0 ? total / count : NAN;
    if (o.stage == Stage::kFull && count > 0) {
      for (std::size_t l = 0; l < 3; ++l) {
        v.layer_recall[l] = layer_succ[l] / count;
        v.layer_rte_m[l] = layer_succ[l] > 0 ? layer_rte[l] / layer_succ[l] : NAN;
        v.layer_rre_deg[l] = layer_succ[l] > 0 ? layer_rre[l] / layer_succ[l] : NAN;
      }
      v.recall = v.layer_recall[0], v.rte_mean_m = v.layer_rte_m[0], v.rre_mean_deg = v.layer_rre_deg[0];
    }
    set_modes();
    return v;
  }

  struct Validations {
    EpochValidation main;  // at `gap`
    double selection_loss = NAN;
    std::vector<nlohmann::json> records;  // the log's "val" and (with val_min_gap) "val_short" records
  };
  // The epoch end's validations. "val" keeps the spacing `gap` alone (comparable across a run's history); with
  // val_min_gap the shorter spacings follow as "val_short", and best.pt is chosen on their weighted losses.
  Validations validations(double elapsed_s) {
    auto record = [&](const char* type, const EpochValidation& e) {
      return nlohmann::json{{"type", type},
                            {"step", step},
                            {"epoch", epoch},
                            {"loss", e.loss},
                            {"pairs", e.pairs},
                            {"recall", e.recall},
                            {"rte_mean_m", e.rte_mean_m},
                            {"rre_mean_deg", e.rre_mean_deg},
                            {"inlier_ratio", e.inlier_ratio},
                            {"repeatability", e.repeatability},
                            {"coarse_top5_inlier_ratio", e.coarse_top5_inlier_ratio},
                            {"layer_recall", e.layer_recall},
                            {"layer_rte_m", e.layer_rte_m},
                            {"layer_rre_deg", e.layer_rre_deg},
                            {"elapsed_s", elapsed_s}};
    };
    Validations out;
    out.main = validate(val_loader.get());
    out.selection_loss = out.main.loss;
    out.records.push_back(record("val", out.main));
    if (val_short_loader) {
      const EpochValidation shorter = validate(val_short_loader.get());
      if (out.main.pairs > 0 && shorter.pairs > 0)
        out.selection_loss = val_weight * out.main.loss + (1 - val_weight) * shorter.loss;
      out.records.back()["selection_loss"] = out.selection_loss;
      out.records.push_back(record("val_short", shorter));
    }
    return out;
  }
};

Trainer::Trainer(TrainOptions options, std::unique_ptr<Distributed> distributed) : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.o = std::move(options);
  s.dist = std::move(distributed);
  s.is_root = !s.dist || s.dist->rank() == 0;
  if (s.o.batch_size <= 0) throw Error("train: batch size must be positive");
  if (s.o.descriptor_loss != "matching" && s.o.descriptor_loss != "nce")
    throw Error("train: --descriptor-loss must be matching or nce, got '" + s.o.descriptor_loss + "'");
  // Fresh weights (a new model, the layers --init lacks) are drawn from LibTorch's generator seeded with the run's
  // seed, while the trainer is built; no step draws from it (the loader and the augmentations have their own).
  const model::ScopedTorchSeed torch_seed(s.o.seed);
  try {
    s.device = torch::Device(s.o.device);
  } catch (const c10::Error&) {
    throw Error("train: unknown device '" + s.o.device + "' (expected cpu, cuda or cuda:N)");
  }
  if (s.device.is_cuda() && !torch::cuda::is_available())
    throw Error("train: --device " + s.o.device + " but this LibTorch sees no CUDA device");

  const std::string last = (fs::path(s.o.out_dir) / "last.pt").string();
  if (s.o.resume && !fs::exists(last)) throw FileError(last, "--resume: no checkpoint to resume from");
  if (!s.o.resume && s.is_root && !s.o.out_dir.empty() && fs::exists(last))
    throw FileError(last, "the output folder already holds a run: pass --resume to continue it, or another --out");
  if (!s.o.resume && !s.o.init_checkpoint.empty() && s.o.stage == Stage::kDetector)
    throw Error("train: stage detector starts from scratch; --init is for the descriptor and full stages");

  // Weights: from the run being resumed, from the previous stage, or fresh.
  torch::serialize::InputArchive optimizer_state;
  nlohmann::json resumed_selection;  // what the resumed run's best_val_loss measured
  if (s.o.resume) {
    std::optional<std::string> resumed_mounting;  // absent in runs from before the option: not checked
    s.net = model::load_checkpoint(last, s.device, nullptr, nullptr, [&](torch::serialize::InputArchive& a) {
      c10::IValue state, curves;
      if (!a.try_read("train_state", state)) throw FileError(last, "not a training checkpoint (no train_state)");
      const auto j = nlohmann::json::parse(state.toStringRef());
      if (j.at("stage") != stage_name(s.o.stage))
        throw FileError(last, std::string("checkpoint is of stage ") + j.at("stage").get<std::string>() +
                                  ", this run is stage " + stage_name(s.o.stage));
      s.epoch = j.at("epoch");
      s.position = j.at("position");
      s.step = j.at("step");
      if (j.contains("sensor_mounting")) resumed_mounting = j.at("sensor_mounting").get<std::string>();
      // JSON has no infinity: "no validation yet" is stored as null.
      s.best_val_loss = j.at("best_val_loss").is_null() ? std::numeric_limits<double>::infinity()
                                                        : j.at("best_val_loss").get<double>();
      // Runs from before val_min_gap validated at their one spacing.
      resumed_selection =
          j.contains("selection") ? j.at("selection") : nlohmann::json{{"val_min_gap", 0}, {"val_weight", 1.0}};
      if (a.try_read("curves", curves))
        s.curves = TrainingCurves::from_json(nlohmann::json::parse(curves.toStringRef()));
      a.read("optimizer", optimizer_state);
    });
    const std::string conflict = s.o.architecture.first_conflict(s.net->options());
    if (!conflict.empty())
      throw FileError(last, "--resume: the run was trained with " + conflict + " otherwise; drop the switch");
    // Resuming with another mounting would train on differently turned scans without a word.
    if (resumed_mounting && *resumed_mounting != s.o.sensor_mounting)
      throw FileError(last, "--resume: the run was trained with --sensor-mounting '" + *resumed_mounting +
                                "', this command gives '" + s.o.sensor_mounting + "'");
  } else if (!s.o.init_checkpoint.empty()) {
    s.net = model::load_checkpoint(s.o.init_checkpoint, s.device);
    if (!s.o.architecture.first_conflict(s.net->options()).empty()) {
      model::HDMNetOptions m = s.net->options();
      s.o.architecture.apply(m);
      std::vector<std::string> fresh;
      s.net = model::with_architecture(s.net, m, &fresh);
      if (s.is_root)
        std::printf("init: %s with the switches given; %zu weights start fresh (%s%s)\n", s.o.init_checkpoint.c_str(),
                    fresh.size(), fresh.empty() ? "" : fresh.front().c_str(), fresh.size() > 1 ? ", ..." : "");
    }
  } else {
    s.o.architecture.apply(s.o.model);
    s.net = HDMNet(s.o.model);
    s.net->to(s.device);
  }
  if (!s.o.resume && (s.o.num_points > 0 || !s.o.keypoints.empty())) {  // a resumed run keeps its own sizes
    model::HDMNetOptions m = s.net->options();
    if (s.o.num_points > 0) m.num_points = s.o.num_points;
    if (!s.o.keypoints.empty()) {
      if (s.o.keypoints.size() != 3) throw Error("train: --keypoints takes three numbers (layers 1, 2, 3)");
      for (std::size_t l = 0; l < 3; ++l) m.layers[l].num_keypoints = s.o.keypoints[l];
    }
    s.net = model::with_sampling(s.net, m);  // validates m
  }
  s.o.model = s.net->options();

  // What learns in this stage (docs/design/model.md "Training stages"): the detector alone in 1a; everything but the
  // detector in 1b and 2.
  std::set<const void*> detector;
  for (const auto& p : s.net->pyramid()->detector_parameters()) detector.insert(p.unsafeGetTensorImpl());
  for (auto& p : s.net->parameters()) {
    const bool is_detector = detector.count(p.unsafeGetTensorImpl()) > 0;
    const bool learn = s.o.stage == Stage::kDetector ? is_detector : !is_detector || s.detector_learns();
    p.set_requires_grad(learn);
    if (learn) s.trainable.push_back(p);
  }
  s.optimizer = std::make_unique<torch::optim::Adam>(s.trainable, torch::optim::AdamOptions(s.o.lr));
  if (s.o.resume) {
    try {
      s.optimizer->load(optimizer_state);  // read on the CPU: Adam's moments follow the parameters to the device
    } catch (const c10::Error&) {
      throw FileError(last,
                      "--resume: its optimizer state does not fit the parameters this command trains (resume "
                      "with the run's own options, OUT/options.json: --stage, --train-detector, ...)");
    }
    for (auto& [key, state] : s.optimizer->state()) {
      auto& adam = static_cast<torch::optim::AdamParamState&>(*state);
      adam.exp_avg(adam.exp_avg().to(s.device));
      adam.exp_avg_sq(adam.exp_avg_sq().to(s.device));
      if (adam.max_exp_avg_sq().defined()) adam.max_exp_avg_sq(adam.max_exp_avg_sq().to(s.device));
    }
  }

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
  if (!s.o.val_data.root.empty()) {
    // A validation's pairs: max_val_pairs spread over the list, then (val_both_directions) their reverses.
    auto validation_pairs = [&](const DatasetSpec& spec) {
      std::vector<ScanPair> pairs = load_scan_pairs(spec);
      if (s.o.max_val_pairs > 0 && pairs.size() > static_cast<std::size_t>(s.o.max_val_pairs))
        pairs = evenly_spaced(pairs, static_cast<std::size_t>(s.o.max_val_pairs));
      return s.o.val_both_directions ? with_reversed_pairs(pairs) : pairs;
    };
    const std::vector<ScanPair> pairs = validation_pairs(s.o.val_data);
    LoaderOptions vo = lo;  // the same samples at every validation, in list order
    vo.seed = s.o.seed + 1;
    if (!pairs.empty()) s.val_loader = std::make_unique<PairLoader>(pairs, vo);
    if (s.o.val_min_gap > 0) {
      // The shorter spacings: val_min_gap..gap-1, each once (one spacing alone when that is a single one).
      DatasetSpec shorter = s.o.val_data;
      shorter.gap = spacing_of(s.o.val_data) - 1;
      shorter.min_gap = s.o.val_min_gap < shorter.gap ? s.o.val_min_gap : 0;
      shorter.gap_share = 0;
      if (!shorter.pair_lists.empty())
        throw Error("train: --val-min-gap needs validation pairs from the poses or tables; pair lists fix their pairs");
      if (shorter.gap < 1 || s.o.val_min_gap > shorter.gap)
        throw Error("train: --val-min-gap " + std::to_string(s.o.val_min_gap) + " must be below the spacing " +
                    std::to_string(spacing_of(s.o.val_data)));
      const std::vector<ScanPair> short_pairs = validation_pairs(shorter);
      if (!short_pairs.empty()) s.val_short_loader = std::make_unique<PairLoader>(short_pairs, vo);
      s.val_weight = s.val_short_loader ? longest_spacing_share(s.o.train_data) : 1;
    }
  }
  // Checkpoints from before the validation pairs were part of the selection: the pairs the run started with
  // (OUT/options.json) stand for them; without that file they are unknown, and best.pt is chosen afresh.
  if (s.o.choose_best_afresh && !s.o.resume) throw Error("train: --choose-best-afresh needs --resume");
  if (s.o.resume && !resumed_selection.contains("val_sequences")) {
    const fs::path started = fs::path(s.o.out_dir) / "options.json";
    try {
      const auto j = nlohmann::json::parse(std::ifstream(started));
      resumed_selection["val_sequences"] = j.at("val_data").at("sequences");
      resumed_selection["max_val_pairs"] = j.at("max_val_pairs");
      resumed_selection["val_both_directions"] = j.at("val_both_directions");
    } catch (const nlohmann::json::exception&) {
      resumed_selection["val_sequences"] = nullptr;  // unknown: differs from any
    }
  }
  if (s.o.resume && (s.o.choose_best_afresh || resumed_selection != s.selection())) {
    s.best_val_loss = std::numeric_limits<double>::infinity();  // incomparable losses: best.pt is chosen afresh
    s.selection_changed_from = resumed_selection;
  }
  lo.prefetch = static_cast<std::size_t>(std::max(4, 2 * s.o.batch_size));
  lo.shuffle = true;
  lo.seed = s.o.seed;
  s.train_loader = std::make_unique<PairLoader>(load_scan_pairs(s.o.train_data), lo);
}

Trainer::~Trainer() = default;

StepProfile Trainer::benchmark(int warmup, int steps, const std::string& trace_path, int trace_steps) {
  State& s = *s_;
  if (steps <= 0) throw Error("train: --benchmark needs a positive number of steps");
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
    if (samples.empty()) throw Error("train: --benchmark: the training set has no pairs");
    if (c) c->mark("load");
    s.train_step(samples, c);
    s.position += samples.size();
    ++s.step;
  };
  for (int i = 0; i < warmup; ++i) one_step(nullptr);
  clock.restart();
  const auto t0 = std::chrono::steady_clock::now();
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
  if (!s.val_loader) throw Error("train: --validate-only needs validation pairs (--val-sequences)");
  return s.validations(0).records;
}

bool Trainer::run() {
  State& s = *s_;
  if (s.o.out_dir.empty()) throw Error("train: --out is required");
  if (s.is_root) {
    fs::create_directories(s.o.out_dir);
    // options.json describes the run as it was started (its init checkpoint, its sizes): a resumed run keeps it and
    // logs the resuming command's options instead, which leave those empty.
    const std::string options_path = (fs::path(s.o.out_dir) / "options.json").string();
    const bool keep_options = s.o.resume && fs::exists(options_path);
    if (!keep_options) write_file_atomically(options_path, s.o.to_json().dump(2) + "\n");
    const std::string log_path = (fs::path(s.o.out_dir) / "train_log.jsonl").string();
    cut_partial_last_line(log_path);  // an interrupted write's remains: the next line starts on a line of its own
    s.log.open(log_path, std::ios::app);
    if (!s.log) throw FileError((fs::path(s.o.out_dir) / "train_log.jsonl").string(), "cannot open for appending");
    if (keep_options) s.log_line({{"type", "resume"}, {"step", s.step}, {"options", s.o.to_json()}});
    if (!s.selection_changed_from.is_null()) {
      s.log_line({{"type", "selection_changed"},
                  {"step", s.step},
                  {"from", s.selection_changed_from},
                  {"to", s.selection()},
                  {"requested", s.o.choose_best_afresh}});
      if (s.selection_changed_from != s.selection())
        std::printf("resume: the validation differs from the run's (%s, now %s): best.pt is chosen afresh\n",
                    s.selection_changed_from.dump().c_str(), s.selection().dump().c_str());
      if (s.o.choose_best_afresh) std::printf("resume: best.pt is chosen afresh, as asked (--choose-best-afresh)\n");
    }
  }
  const auto t_start = std::chrono::steady_clock::now();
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
    auto t_window = std::chrono::steady_clock::now();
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
        t_window = std::chrono::steady_clock::now();
      }
      if (s.o.checkpoint_every_steps > 0 && s.step % s.o.checkpoint_every_steps == 0) s.save("last.pt");
      const bool out_of_time = s.o.max_hours > 0 && seconds_since(t_start) > s.o.max_hours * 3600;
      const bool asked = s.o.stop_requested && s.o.stop_requested();
      // Every rank must stop at the same step (a rank still training would wait for the others forever): the
      // clocks differ, and a signal may reach one rank only, so they stop when any of them wants to.
      double why = asked ? 2 : out_of_time ? 1 : 0;
      if (s.dist && (s.o.max_hours > 0 || s.o.stop_requested)) why = s.dist->all_reduce_max(why);
      if (why > 0) stop_reason = why > 1 ? "interrupted" : "max_hours";
      if (s.o.max_total_steps > 0 && steps_this_run >= s.o.max_total_steps && stop_reason.empty())
        stop_reason = "max_steps";
      if (!stop_reason.empty()) break;
    }
    if (!stop_reason.empty()) break;
    // Epoch end: validate, keep the best, checkpoint.
    const auto vals = s.validations(seconds_since(t_start));
    for (const auto& record : vals.records) s.log_line(record);
    const EpochValidation& v = vals.main;
    const double selection_loss = vals.selection_loss;
    s.curves.add_val(s.step, v.loss, v.recall, v.rte_mean_m, v.rre_mean_deg);
    ++s.epoch;
    s.position = 0;
    if (v.pairs > 0 && selection_loss < s.best_val_loss) {
      s.best_val_loss = selection_loss;
      s.save("best.pt");
    }
    s.save("last.pt");
    if (s.is_root) s.curves.write_png((fs::path(s.o.out_dir) / "curves.png").string());
  }
  const bool stopped_early = !stop_reason.empty();
  if (stopped_early) {
    s.save("last.pt");
    if (s.is_root) s.curves.write_png((fs::path(s.o.out_dir) / "curves.png").string());
  }
  bar.finish();
  if (s.dist) {
    // Replicas must hold identical parameters: compare with rank 0's.
    double diff = 0;
    {
      torch::NoGradGuard g;
      std::vector<torch::Tensor> copies;
      for (auto& p : s.net->parameters()) copies.push_back(p.detach().clone());
      s.dist->broadcast_from_rank0(copies);
      std::size_t i = 0;
      for (auto& p : s.net->parameters()) diff = std::max(diff, (p.detach() - copies[i++]).abs().max().item<double>());
    }
    diff = s.dist->all_reduce_max(diff);
    s.log_line({{"type", "replicas"}, {"world_size", s.dist->world_size()}, {"max_parameter_difference", diff}});
  }
  s.log_line({{"type", "end"},
              {"step", s.step},
              {"epoch", s.epoch},
              {"stopped_early", stopped_early},
              {"stop_reason", stop_reason},
              {"elapsed_s", seconds_since(t_start)}});
  return !stopped_early;
}

}  // namespace hdmnet::train
