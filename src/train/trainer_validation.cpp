// The trainer's validation: the selection loss and recall on held-out pairs, and best.pt. (Trainer::State,
// src/train/trainer_state.h)
#include "trainer_state.h"

namespace hdmnet::train {

namespace fs = std::filesystem;

namespace trainer_detail {

std::vector<ScanPair> evenly_spaced(const std::vector<ScanPair>& pairs, std::size_t n) {
  std::vector<ScanPair> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(pairs[i * pairs.size() / n]);
  return out;
}

}  // namespace trainer_detail

using namespace trainer_detail;

EpochValidation Trainer::State::validate(PairLoader* loader) {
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
      const double r = model::descriptor_inlier_ratio(S.keypoints, S.descriptors, T.keypoints, T.descriptors, b.R, b.t);
      if (!std::isnan(r)) inlier_sum[layer] += r, inlier_n[layer] += 1;
      repeat_sum[layer] += model::keypoint_repeatability(S.keypoints, T.keypoints, b.R, b.t);
    }
    if (o.stage == Stage::kFull) {
      top5_sum += model::confident_inlier_ratio(out.steps[2], b.R, b.t, 5);
      const Transform T_gt = to_transform(b.R[0], b.t[0]);
      // Each layer's own estimate (layer 3 = coarse: where the error is made; layer 1 = the result).
      for (std::size_t l = 0; l < 3; ++l) {
        const geometry::PairError e = geometry::evaluate_pair(to_transform(out.steps[l].R[0], out.steps[l].t[0]), T_gt);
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

Trainer::State::Validations Trainer::State::validations(double elapsed_s) {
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

void Trainer::State::make_validation_loaders(const LoaderOptions& lo) {
  if (!o.val_data.root.empty()) {
    // A validation's pairs: max_val_pairs spread over the list, then (val_both_directions) their reverses.
    auto validation_pairs = [&](const DatasetSpec& spec) {
      std::vector<ScanPair> pairs = load_scan_pairs(spec);
      if (o.max_val_pairs > 0 && pairs.size() > static_cast<std::size_t>(o.max_val_pairs))
        pairs = evenly_spaced(pairs, static_cast<std::size_t>(o.max_val_pairs));
      return o.val_both_directions ? with_reversed_pairs(pairs) : pairs;
    };
    const std::vector<ScanPair> pairs = validation_pairs(o.val_data);
    LoaderOptions vo = lo;  // the same samples at every validation, in list order
    vo.seed = o.seed + 1;
    if (!pairs.empty()) val_loader = std::make_unique<PairLoader>(pairs, vo);
    if (o.val_min_gap > 0) {
      // The shorter spacings: val_min_gap..gap-1, each once (one spacing alone when that is a single one).
      DatasetSpec shorter = o.val_data;
      shorter.gap = spacing_of(o.val_data) - 1;
      shorter.min_gap = o.val_min_gap < shorter.gap ? o.val_min_gap : 0;
      shorter.gap_share = 0;
      if (!shorter.pair_lists.empty())
        throw Error("train: `val_min_gap` needs validation pairs from the poses or tables; pair lists fix their pairs");
      if (shorter.gap < 1 || o.val_min_gap > shorter.gap)
        throw Error("train: `val_min_gap` " + std::to_string(o.val_min_gap) + " must be below the spacing " +
                    std::to_string(spacing_of(o.val_data)));
      const std::vector<ScanPair> short_pairs = validation_pairs(shorter);
      if (!short_pairs.empty()) val_short_loader = std::make_unique<PairLoader>(short_pairs, vo);
      val_weight = val_short_loader ? longest_spacing_share(o.train_data) : 1;
    }
  }
}

void Trainer::State::compare_selection(nlohmann::json resumed_selection) {
  // Checkpoints from before the validation pairs were part of the selection: the pairs the run started with
  // (OUT/options.json) stand for them; without that file they are unknown, and best.pt is chosen afresh.
  if (!resumed_selection.contains("val_sequences")) {
    const fs::path started = fs::path(o.out_dir) / "options.json";
    try {
      const auto j = nlohmann::json::parse(std::ifstream(started));
      resumed_selection["val_sequences"] = j.at("val_data").at("sequences");
      resumed_selection["max_val_pairs"] = j.at("max_val_pairs");
      resumed_selection["val_both_directions"] = j.at("val_both_directions");
    } catch (const nlohmann::json::exception&) {
      resumed_selection["val_sequences"] = nullptr;  // unknown: differs from any
    }
  }
  if (o.choose_best_afresh || resumed_selection != selection()) {
    best_val_loss = std::numeric_limits<double>::infinity();  // incomparable losses: best.pt is chosen afresh
    selection_changed_from = resumed_selection;
  }
}

void Trainer::State::end_epoch(double elapsed_s) {
  // Epoch end: validate, keep the best, checkpoint.
  const auto vals = validations(elapsed_s);
  for (const auto& record : vals.records) log_line(record);
  const EpochValidation& v = vals.main;
  const double selection_loss = vals.selection_loss;
  curves.add_val(step, v.loss, v.recall, v.rte_mean_m, v.rre_mean_deg);
  ++epoch;
  position = 0;
  if (v.pairs > 0 && selection_loss < best_val_loss) {
    best_val_loss = selection_loss;
    save("best.pt");
  }
  save("last.pt");
  if (is_root) curves.write_png((fs::path(o.out_dir) / "curves.png").string());
}

}  // namespace hdmnet::train
