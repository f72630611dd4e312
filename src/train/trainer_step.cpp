// One training step: batches from the loader's samples (augmented), the losses, the update. (Trainer::State,
// src/train/trainer_state.h)
#include "trainer_state.h"

namespace hdmnet::train {

namespace fs = std::filesystem;

namespace trainer_detail {

torch::Tensor cloud_tensor(const PointCloud& c) {
  return torch::from_blob(const_cast<Eigen::Vector3f*>(c.xyz.data()), {static_cast<int64_t>(c.size()), 3},
                          torch::kFloat)
      .clone();
}

void augment(PairSample& s, const TrainOptions& o, int epoch) {
  if (o.augment_reverse && Rng(pair_seed(o.seed ^ 0x5A5A5A5Aull, epoch, s.pair_index, 3)).uniform(0, 1) < 0.5) {
    std::swap(s.source, s.target);
    s.T_target_source = s.T_target_source.inverse();
  }
  if (o.augment_yaw_deg <= 0 && o.augment_tilt_deg <= 0) return;
  Rng rng(pair_seed(o.seed ^ 0xA5A5A5A5ull, epoch, s.pair_index, 2));
  const double d2r = M_PI / 180.0;
  Transform A = Transform::Identity();
  A.linear() = geometry::rotation_from_ypr(rng.uniform(-o.augment_yaw_deg, o.augment_yaw_deg) * d2r,
                                           rng.uniform(-o.augment_tilt_deg, o.augment_tilt_deg) * d2r,
                                           rng.uniform(-o.augment_tilt_deg, o.augment_tilt_deg) * d2r);
  s.source = transformed(s.source, A);
  s.T_target_source = s.T_target_source * A.inverse();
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

}  // namespace trainer_detail

using namespace trainer_detail;

double Trainer::State::lr_for_epoch(int e) const {
  return o.lr * std::pow(o.lr_gamma, o.lr_step_epochs > 0 ? e / o.lr_step_epochs : 0);
}

void Trainer::State::set_lr(double lr) {
  for (auto& g : optimizer->param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
}

void Trainer::State::set_modes() {
  net->train();
  if (o.freeze_batch_norm) {
    for (auto& m : net->modules(/*include_self=*/false))
      if (dynamic_cast<torch::nn::BatchNorm1dImpl*>(m.get())) m->eval();
  }
  if (o.stage != Stage::kDetector && !detector_learns())  // the paper freezes the detector in stages 1b and 2
    for (auto& m : net->pyramid()->named_children())
      if (m.key().rfind("detector", 0) == 0) m.value()->eval();
  if (o.fine_layers_only)  // the pyramid's and the coarse layer's BatchNorm statistics stay the start's
    for (auto& m : net->named_children())
      if (!learns_with_fine_layers_only(m.key())) m.value()->eval();
}

torch::Tensor Trainer::State::loss_of(const Batch& b, HDMNetOutput* out_full, PhaseClock* clock) {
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
    // With the descriptors frozen their loss teaches nothing (TrainOptions::fine_layers_only).
    if (o.full_matching_weight > 0 && !o.fine_layers_only)
      loss = loss + o.full_matching_weight * descriptor_loss(s, t, b, shared);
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

std::vector<PairSample> Trainer::State::next_samples(std::size_t per_epoch) {
  std::vector<PairSample> samples;
  while (samples.size() < static_cast<std::size_t>(o.batch_size) && position + samples.size() < per_epoch) {
    auto sample = train_loader->next();
    if (!sample) break;
    augment(*sample, o, epoch);
    samples.push_back(std::move(*sample));
  }
  return samples;
}

Trainer::State::StepResult Trainer::State::train_step(std::vector<PairSample>& samples, PhaseClock* clock) {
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

torch::Tensor Trainer::State::descriptor_loss(const model::PyramidOutput& s, const model::PyramidOutput& t,
                                              const Batch& b, const model::PyramidNeighbours* neighbours) {
  if (o.descriptor_loss == "nce")
    return model::contrastive_descriptor_loss(s, t, b.R, b.t, /*radius_m=*/1.0, /*temperature=*/1.0, neighbours);
  return model::matching_loss(s, t, b.R, b.t, {o.matching_temperature});
}

void Trainer::State::make_optimizer(const std::string& last, torch::serialize::InputArchive& optimizer_state) {
  // What learns in this stage (docs/design/model.md "Training stages"): the detector alone in 1a; everything but the
  // detector in 1b and 2.
  std::set<const void*> detector;
  // With fine_layers_only, the fine layers alone.
  for (const auto& p : net->pyramid()->detector_parameters()) detector.insert(p.unsafeGetTensorImpl());
  for (auto& item : net->named_parameters()) {
    auto& p = item.value();
    const bool is_detector = detector.count(p.unsafeGetTensorImpl()) > 0;
    const bool learn = (o.stage == Stage::kDetector ? is_detector : !is_detector || detector_learns()) &&
                       learns_with_fine_layers_only(item.key());
    p.set_requires_grad(learn);
    if (learn) trainable.push_back(p);
  }
  optimizer = std::make_unique<torch::optim::Adam>(trainable, torch::optim::AdamOptions(o.lr));
  if (o.resume) {
    try {
      optimizer->load(optimizer_state);  // read on the CPU: Adam's moments follow the parameters to the device
    } catch (const c10::Error&) {
      throw FileError(last,
                      "`resume`: its optimizer state does not fit the parameters this command trains (resume "
                      "with the run's own options, OUT/options.json: `stage`, `train_detector`, ...)");
    }
    for (auto& [key, state] : optimizer->state()) {
      auto& adam = static_cast<torch::optim::AdamParamState&>(*state);
      adam.exp_avg(adam.exp_avg().to(device));
      adam.exp_avg_sq(adam.exp_avg_sq().to(device));
      if (adam.max_exp_avg_sq().defined()) adam.max_exp_avg_sq(adam.max_exp_avg_sq().to(device));
    }
  }
}

std::string Trainer::State::stop_reason_after_step(int64_t steps_this_run, SteadyClock::time_point t_start) {
  const bool out_of_time = o.max_hours > 0 && seconds_since(t_start) > o.max_hours * 3600;
  const bool asked = o.stop_requested && o.stop_requested();
  // Every rank must stop at the same step (a rank still training would wait for the others forever): the
  // clocks differ, and a signal may reach one rank only, so they stop when any of them wants to.
  double why = asked ? 2 : out_of_time ? 1 : 0;
  if (dist && (o.max_hours > 0 || o.stop_requested)) why = dist->all_reduce_max(why);
  if (why > 0) return why > 1 ? "interrupted" : "max_hours";
  if (o.max_total_steps > 0 && steps_this_run >= o.max_total_steps) return "max_steps";
  return "";
}

void Trainer::State::compare_replicas() {
  // Replicas must hold identical parameters: compare with rank 0'
  double diff = 0;
  {
    torch::NoGradGuard g;
    std::vector<torch::Tensor> copies;
    for (auto& p : net->parameters()) copies.push_back(p.detach().clone());
    dist->broadcast_from_rank0(copies);
    std::size_t i = 0;
    for (auto& p : net->parameters()) diff = std::max(diff, (p.detach() - copies[i++]).abs().max().item<double>());
  }
  diff = dist->all_reduce_max(diff);
  log_line({{"type", "replicas"}, {"world_size", dist->world_size()}, {"max_parameter_difference", diff}});
}

}  // namespace hdmnet::train
