// Training: an interrupted run resumes exactly; 2-process data-parallel training equals one process on the
// combined batch, and leaves both replicas identical.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <torch/torch.h>
#include <cstdlib>
#include <map>

#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "hdmnet/core/error.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/sim/simulate.h"
#include "hdmnet/train/trainer.h"
#include "hdmnet/train/training_curves.h"
#include "test_util.h"
#include "tiny_model.h"

extern char** environ;

using namespace hdmnet;
namespace fs = std::filesystem;

namespace {

// One simulated dataset for the whole suite: sequence 00 for training, 01 for validation.
const std::string& dataset() {
  static hdmnet::test::TempDir dir;
  static const std::string root = [] {
    sim::SimulateOptions o;
    o.out_dir = dir.file("sim");
    o.sequences = {0, 1};
    o.frames = 12;
    o.seed = 5;
    o.threads = 2;
    sim::simulate_dataset(o);
    return o.out_dir;
  }();
  return root;
}

train::TrainOptions options(const std::string& out, int batch) {
  train::TrainOptions o;
  o.stage = train::Stage::kFull;
  o.model = model::test::tiny_options();
  o.train_data.root = dataset();
  o.train_data.sequences = {0};
  o.train_data.gap = 4;
  o.out_dir = out;
  o.epochs = 1;
  o.batch_size = batch;
  o.max_steps_per_epoch = 4;
  o.checkpoint_every_steps = 1;
  o.log_every_steps = 1;
  o.loader_threads = 1;
  o.seed = 3;
  return o;
}

std::vector<torch::Tensor> weights(const std::string& checkpoint) {
  auto net = model::load_checkpoint(checkpoint, torch::kCPU);
  std::vector<torch::Tensor> w;
  for (auto& p : net->parameters()) w.push_back(p.detach().clone());
  for (auto& b : net->buffers()) w.push_back(b.detach().clone().to(torch::kDouble));
  return w;
}

double max_difference(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  EXPECT_EQ(a.size(), b.size());
  double d = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    d = std::max(d, (a[i].to(torch::kDouble) - b[i].to(torch::kDouble)).abs().max().item<double>());
  return d;
}

// A tiny model with seed 3's weights, saved to `path` as a trained checkpoint: the start of the fine-tuning tests.
model::HDMNet save_start(const std::string& path) {
  torch::manual_seed(3);
  model::HDMNet start(model::test::tiny_options());
  model::save_checkpoint(path, start, {{"trained", true}});
  return start;
}

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

}  // namespace

TEST(Train, InterruptedRunResumesExactly) {
  hdmnet::test::TempDir dir;
  // A: four steps in one go. B: two steps, stop, resume for the rest.
  {
    train::Trainer a(options(dir.file("a"), 2));
    EXPECT_TRUE(a.run());
  }
  {
    auto o = options(dir.file("b"), 2);
    o.max_total_steps = 2;
    train::Trainer b(o);
    EXPECT_FALSE(b.run());  // stopped early
  }
  const std::string options_b = read_text(dir.file("b/options.json"));
  {
    auto o = options(dir.file("b"), 2);
    o.resume = true;
    o.log_every_steps = 7;  // the resuming command's options differ from the run's
    train::Trainer b(o);
    EXPECT_TRUE(b.run());
  }
  // options.json still describes the run as started; the resuming command's options are in the log.
  EXPECT_EQ(read_text(dir.file("b/options.json")), options_b);
  EXPECT_NE(read_text(dir.file("b/train_log.jsonl")).find("\"type\":\"resume\""), std::string::npos);
  const auto wa = weights(dir.file("a/last.pt")), wb = weights(dir.file("b/last.pt"));
  EXPECT_LT(max_difference(wa, wb), 1e-6);
  // The checkpoint names the sensor that simulated its training data, and the mounting of that sensor's scans.
  const nlohmann::json meta = model::read_checkpoint_info(dir.file("a/last.pt")).metadata;
  EXPECT_EQ(meta.at("sensor").at("name"), "hdl64e");
  EXPECT_EQ(meta.at("sensor").at("beams"), 64);
  EXPECT_EQ(meta.at("sensor").at("axes"), "kitti");
  EXPECT_EQ(meta.at("sensor_mounting"), "kitti");
  // The sensor given for real scans wins over the data's description.
  {
    auto o = options(dir.file("c"), 2);
    o.max_total_steps = 1;
    o.sensor = {{"name", "vlp16"}, {"beams", 16}};
    train::Trainer c(o);
    c.run();
  }
  EXPECT_EQ(model::read_checkpoint_info(dir.file("c/last.pt")).metadata.at("sensor").at("name"), "vlp16");
  // Training moved the weights away from their initialisation (same seed, same init).
  torch::manual_seed(3);
  model::HDMNet fresh(model::test::tiny_options());
  std::vector<torch::Tensor> w0;
  for (auto& p : fresh->parameters()) w0.push_back(p.detach().clone());
  std::vector<torch::Tensor> wa_params(wa.begin(), wa.begin() + static_cast<long>(w0.size()));
  EXPECT_GT(max_difference(w0, wa_params), 1e-4);
  // The log records both runs of B.
  const std::string log = read_text(dir.file("b/train_log.jsonl"));
  EXPECT_NE(log.find("\"stopped_early\":true"), std::string::npos);
  EXPECT_NE(log.find("\"stopped_early\":false"), std::string::npos);
  // A run folder is not overwritten by a new run.
  EXPECT_THROW({ train::Trainer again(options(dir.file("a"), 2)); }, FileError);
}

TEST(Train, AStopRequestCheckpointsItsStepAndTheRunResumesExactly) {
  hdmnet::test::TempDir dir;
  {
    train::Trainer a(options(dir.file("a"), 2));  // four steps in one go
    EXPECT_TRUE(a.run());
  }
  int polls = 0;
  {
    auto o = options(dir.file("b"), 2);
    o.checkpoint_every_steps = 100;                   // no periodic checkpoint within the epoch: only the stop's
    o.stop_requested = [&] { return ++polls >= 3; };  // polled after every step: asked after the third
    train::Trainer b(o);
    EXPECT_FALSE(b.run());
  }
  EXPECT_EQ(polls, 3);
  const std::string log = read_text(dir.file("b/train_log.jsonl"));
  EXPECT_NE(log.find("\"step\":3,\"stop_reason\":\"interrupted\",\"stopped_early\":true"), std::string::npos) << log;
  {
    auto o = options(dir.file("b"), 2);
    o.resume = true;
    train::Trainer b(o);
    EXPECT_TRUE(b.run());  // the fourth step
  }
  EXPECT_LT(max_difference(weights(dir.file("a/last.pt")), weights(dir.file("b/last.pt"))), 1e-6);
}

TEST(Train, ShorterSpacingsValidateTooAndBestIsChosenAfreshOnTheirWeightedLosses) {
  hdmnet::test::TempDir dir;
  auto o = options(dir.file("run"), 2);
  o.train_data.min_gap = 2;  // spacings 2, 3 and 4, half of the pairs at 4
  o.train_data.gap_share = 0.5;
  o.val_data = o.train_data;
  o.val_data.sequences = {1};
  o.val_data.min_gap = 0;
  o.val_data.gap_share = 0;
  o.max_val_pairs = 2;
  o.max_steps_per_epoch = 1;
  {
    train::Trainer t(o);  // epoch 0: the validation at spacing 4 alone
    EXPECT_TRUE(t.run());
  }
  EXPECT_EQ(model::read_checkpoint_info(dir.file("run/best.pt")).metadata.at("step"), 1);
  o.resume = true;
  o.epochs = 2;
  o.val_min_gap = 1;  // epoch 1: spacings 1-3 too
  {
    train::Trainer t(o);
    EXPECT_TRUE(t.run());
  }
  std::vector<nlohmann::json> val, val_short, changed;
  std::ifstream log(dir.file("run/train_log.jsonl"));
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j.at("type") == "val") val.push_back(j);
    if (j.at("type") == "val_short") val_short.push_back(j);
    if (j.at("type") == "selection_changed") changed.push_back(j);
  }
  ASSERT_EQ(val.size(), 2u);
  ASSERT_EQ(val_short.size(), 1u);
  ASSERT_EQ(changed.size(), 1u);
  EXPECT_EQ(changed[0].at("from").at("val_min_gap"), 0);
  EXPECT_EQ(changed[0].at("to").at("val_min_gap"), 1);
  EXPECT_FALSE(val[0].contains("selection_loss"));
  // Each layer's own estimate is logged; layer 1's is the result.
  ASSERT_EQ(val[1].at("layer_recall").size(), 3u);
  EXPECT_EQ(val[1].at("layer_recall")[0], val[1].at("recall"));
  EXPECT_EQ(val[1].at("layer_rte_m")[0], val[1].at("rte_mean_m"));
  EXPECT_EQ(val_short[0].at("pairs"), 2);
  EXPECT_EQ(val_short[0].at("step"), 2);
  // The weight is the training pairs' share at spacing 4 (0.5), worked by hand from the two logged losses.
  const double expected = 0.5 * val[1].at("loss").get<double>() + 0.5 * val_short[0].at("loss").get<double>();
  EXPECT_NEAR(val[1].at("selection_loss").get<double>(), expected, 1e-9);
  // The old best loss measured another validation: the first new validation is the best whatever its loss.
  EXPECT_EQ(model::read_checkpoint_info(dir.file("run/best.pt")).metadata.at("step"), 2);
  {
    // --validate-only of the last checkpoint (saved after that validation) repeats the run's last validations.
    auto again = o;
    again.resume = false;
    again.init_checkpoint = dir.file("run/last.pt");
    again.out_dir.clear();
    train::Trainer t(again);
    const auto records = t.validate_only();
    ASSERT_EQ(records.size(), 2u);
    EXPECT_EQ(records[0].at("type"), "val");
    EXPECT_EQ(records[1].at("type"), "val_short");
    EXPECT_NEAR(records[0].at("loss").get<double>(), val[1].at("loss").get<double>(), 1e-5);
    EXPECT_NEAR(records[1].at("loss").get<double>(), val_short[0].at("loss").get<double>(), 1e-5);
    EXPECT_NEAR(records[0].at("selection_loss").get<double>(), val[1].at("selection_loss").get<double>(), 1e-5);
  }
  {
    // Other validation pairs (another sequence too) measure another loss: best.pt is chosen afresh again.
    auto other = o;
    other.epochs = 3;
    other.val_data.sequences = {0, 1};
    train::Trainer t(other);
    EXPECT_TRUE(t.run());
    std::ifstream again(dir.file("run/train_log.jsonl"));
    std::vector<nlohmann::json> changes;
    for (std::string line; std::getline(again, line);)
      if (const auto j = nlohmann::json::parse(line); j.at("type") == "selection_changed") changes.push_back(j);
    ASSERT_EQ(changes.size(), 2u);
    EXPECT_EQ(changes[1].at("from").at("val_sequences"), nlohmann::json({1}));
    EXPECT_EQ(changes[1].at("to").at("val_sequences"), nlohmann::json({0, 1}));
    EXPECT_EQ(model::read_checkpoint_info(dir.file("run/best.pt")).metadata.at("step"), 3);
    // The same pairs, and best.pt chosen afresh on request: logged as asked for.
    other.epochs = 4;
    other.choose_best_afresh = true;
    train::Trainer asked(other);
    EXPECT_TRUE(asked.run());
    std::ifstream log3(dir.file("run/train_log.jsonl"));
    changes.clear();
    for (std::string line; std::getline(log3, line);)
      if (const auto j = nlohmann::json::parse(line); j.at("type") == "selection_changed") changes.push_back(j);
    ASSERT_EQ(changes.size(), 3u);
    EXPECT_EQ(changes[2].at("requested"), true);
    EXPECT_EQ(changes[2].at("from"), changes[2].at("to"));
    EXPECT_EQ(model::read_checkpoint_info(dir.file("run/best.pt")).metadata.at("step"), 4);
  }
  {
    auto fresh = o;  // nothing to resume: nothing to forget
    fresh.resume = false;
    fresh.choose_best_afresh = true;
    EXPECT_THROW(train::Trainer t(fresh), Error);
  }
  o.val_min_gap = 4;  // not below the validation spacing
  try {
    train::Trainer t(o);
    ADD_FAILURE() << "--val-min-gap 4 at spacing 4 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("`val_min_gap` 4 must be below the spacing 4"), std::string::npos) << e.what();
  }
}

TEST(Train, TheDetectorLearnsInStageFullOnlyWhenAsked) {
  hdmnet::test::TempDir dir;
  // A common starting point, then two steps of stage full with and without --train-detector.
  save_start(dir.file("start.pt"));
  auto detector_weights = [](const std::string& checkpoint) {
    auto net = model::load_checkpoint(checkpoint, torch::kCPU);
    std::vector<torch::Tensor> w;
    for (auto& p : net->pyramid()->detector_parameters()) w.push_back(p.detach().clone());
    return w;
  };
  const auto w0 = detector_weights(dir.file("start.pt"));
  for (const bool learn : {false, true}) {
    auto o = options(dir.file(learn ? "learns" : "frozen"), 2);
    o.init_checkpoint = dir.file("start.pt");
    o.max_steps_per_epoch = 2;
    o.train_detector = learn;
    train::Trainer t(o);
    EXPECT_TRUE(t.run());
    const double moved = max_difference(w0, detector_weights(dir.file(learn ? "learns/last.pt" : "frozen/last.pt")));
    if (learn)
      EXPECT_GT(moved, 1e-6);
    else
      EXPECT_EQ(moved, 0.0);
  }
}

TEST(Train, FineLayersOnlyMovesTheFineLayersAndKeepsEveryOtherWeightAndStatistic) {
  hdmnet::test::TempDir dir;
  save_start(dir.file("start.pt"));
  // Every parameter and buffer (BatchNorm statistics included) by name.
  auto named = [](const std::string& checkpoint) {
    auto net = model::load_checkpoint(checkpoint, torch::kCPU);
    std::map<std::string, torch::Tensor> w;
    for (auto& p : net->named_parameters()) w[p.key()] = p.value().detach().clone();
    for (auto& b : net->named_buffers()) w[b.key()] = b.value().detach().clone().to(torch::kDouble);
    return w;
  };
  auto o = options(dir.file("fine"), 2);
  o.init_checkpoint = dir.file("start.pt");
  o.max_steps_per_epoch = 2;
  o.full_matching_weight = 1;  // asked for, and left out: the descriptors it would train are kept
  o.fine_layers_only = true;
  train::Trainer t(o);
  EXPECT_TRUE(t.run());
  const auto before = named(dir.file("start.pt")), after = named(dir.file("fine/last.pt"));
  ASSERT_EQ(before.size(), after.size());
  double fine_moved = 0;
  for (const auto& [name, w0] : before) {
    const double d = (after.at(name).to(torch::kDouble) - w0.to(torch::kDouble)).abs().max().item<double>();
    if (name.rfind("fine", 0) == 0)
      fine_moved = std::max(fine_moved, d);
    else
      EXPECT_EQ(d, 0.0) << name;
  }
  EXPECT_GT(fine_moved, 1e-6);
  // The detector and the coarse layer cannot learn in the same run.
  auto bad = options(dir.file("bad"), 2);
  bad.fine_layers_only = true;
  bad.train_detector = true;
  EXPECT_THROW(train::Trainer{bad}, Error);
  auto fresh = options(dir.file("fresh"), 2);  // nothing to keep: the pyramid would stay at random weights
  fresh.fine_layers_only = true;
  EXPECT_THROW(train::Trainer{fresh}, Error);
}

TEST(Train, AblationSwitchesApplyOnTopOfInitAndKeepThePyramid) {
  // Table 2's protocol: one stage-1 checkpoint, then stage full with a switch off. The switch must hold (it was once
  // silently replaced by --init's options), the pyramid must start from the checkpoint, and a resumed run with a
  // contradicting switch is refused.
  hdmnet::test::TempDir dir;
  model::HDMNet start = save_start(dir.file("start.pt"));
  auto o = options(dir.file("no_fs"), 2);
  o.init_checkpoint = dir.file("start.pt");
  o.max_steps_per_epoch = 1;
  o.epochs = 1;
  o.architecture.feature_similarity = false;
  o.architecture.mask = false;
  {
    train::Trainer t(o);
    EXPECT_TRUE(t.run());
  }
  auto trained = model::load_checkpoint(dir.file("no_fs/last.pt"), torch::kCPU);
  EXPECT_FALSE(trained->options().feature_similarity);
  EXPECT_FALSE(trained->options().mask);
  EXPECT_TRUE(trained->options().double_matching);  // not switched: the checkpoint's
  // The detector is frozen in stage full (no --train-detector): its weights are exactly the checkpoint's.
  std::vector<torch::Tensor> a, b;
  for (auto& p : start->pyramid()->detector_parameters()) a.push_back(p.detach().clone());
  for (auto& p : trained->pyramid()->detector_parameters()) b.push_back(p.detach().clone());
  EXPECT_EQ(max_difference(a, b), 0.0);
  auto again = o;
  again.resume = true;
  again.architecture = {};
  again.architecture.feature_similarity = true;
  EXPECT_THROW({ train::Trainer t(again); }, FileError);
  // Nor may a resume change the axes the run trains in.
  auto turned = o;
  turned.resume = true;
  turned.architecture = {};
  turned.sensor_mounting = "nuscenes";
  EXPECT_THROW({ train::Trainer t(turned); }, FileError);
  auto same = turned;
  same.sensor_mounting = "";  // as the run was trained: resumes
  EXPECT_NO_THROW({ train::Trainer t(same); });
  // Nor its learning rate or its loss: a script's default would replace the run's own without a word.
  for (const std::string key : {"lr", "alpha"}) {
    auto other = same;
    (key == "lr" ? other.lr : other.alpha) *= 8;
    try {
      train::Trainer t(other);
      ADD_FAILURE() << key << ": resumed with another value";
    } catch (const FileError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("the run was trained with `" + key + "`"), std::string::npos) << what;
      EXPECT_NE(what.find("options.json"), std::string::npos) << what;  // the run's record, named
    }
  }
}

TEST(Train, EveryOptionIsEitherKeptOrFreeOnResume) {
  // The run's options as options.json records them: each key is in exactly one of the two lists, so that an option
  // added to TrainOptions::to_json without a choice fails here rather than resuming with the command's value.
  std::set<std::string> keys, listed;
  const nlohmann::json options = train::TrainOptions{}.to_json();
  for (const auto& [key, value] : options.items()) keys.insert(key);
  for (const auto* list : {&train::options_kept_on_resume(), &train::options_free_on_resume()})
    for (const std::string& key : *list) EXPECT_TRUE(listed.insert(key).second) << key << " is listed twice";
  EXPECT_EQ(listed, keys);
}

TEST(Train, BenchmarkTimesEveryPhaseAndWritesNothing) {
  hdmnet::test::TempDir dir;
  auto o = options(dir.file("bench"), 2);
  o.cache_bytes = 64 << 20;
  train::Trainer t(o);
  const train::StepProfile p = t.benchmark(/*warmup=*/1, /*steps=*/3);
  std::vector<std::string> names;
  double sum = 0;
  for (const auto& [name, secs] : p.phases) {
    names.push_back(name);
    EXPECT_GE(secs, 0.0) << name;
    sum += secs;
  }
  const std::vector<std::string> expected = {"load",  "batch", "pyramid",  "coarse",   "fine2",
                                             "fine1", "loss",  "backward", "optimizer"};
  EXPECT_EQ(names, expected);
  EXPECT_EQ(p.steps, 3);
  EXPECT_EQ(p.batch_size, 2);
  EXPECT_LE(sum, p.seconds_per_step * (1 + 1e-9));  // the phases partition the timed steps
  EXPECT_NEAR(p.pairs_per_s, 2 / p.seconds_per_step, 1e-6 * p.pairs_per_s);
  EXPECT_NE(p.to_markdown().find("| backward |"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir.file("bench")));  // no checkpoint, log or options
}

TEST(Train, BudgetCurveLaysResumedSegmentsEndToEnd) {
  hdmnet::test::TempDir dir;
  // Two invocations: the first validates at 100 s and ends at 180 s; the resumed one validates 60 s into itself.
  std::ofstream(dir.file("train_log.jsonl"))
      << R"({"type":"train","step":10,"loss":3.0,"elapsed_s":20.0})"
         "\n"
      << R"({"type":"val","step":50,"recall":0.5,"rte_mean_m":0.4,"rre_mean_deg":0.9,"elapsed_s":100.0})"
         "\n"
      << R"({"type":"end","step":90,"elapsed_s":180.0})"
         "\n"
      << R"({"type":"train","step":100,"loss":2.0,"elapsed_s":10.0})"
         "\n"
      << R"({"type":"val","step":130,"recall":0.75,"rte_mean_m":null,"rre_mean_deg":0.5,"elapsed_s":60.0})"
         "\n";
  const auto c = train::read_budget_curve(dir.file("train_log.jsonl"), "run");
  ASSERT_EQ(c.hours.size(), 2u);
  EXPECT_DOUBLE_EQ(c.hours[0], 100.0 / 3600);
  EXPECT_DOUBLE_EQ(c.hours[1], (180.0 + 60.0) / 3600);
  EXPECT_EQ(c.step, (std::vector<double>{50, 130}));
  EXPECT_EQ(c.recall, (std::vector<double>{0.5, 0.75}));
  EXPECT_DOUBLE_EQ(c.rte_m[0], 0.4);
  EXPECT_TRUE(std::isnan(c.rte_m[1]));  // null: no successful pair
  std::ofstream(dir.file("bad.jsonl")) << "{\"type\":\"val\"\n";
  try {
    train::read_budget_curve(dir.file("bad.jsonl"), "bad");
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("line 1"), std::string::npos) << e.what();
  }
}

TEST(Train, LineageStagesAreLaidEndToEndAndTheLogTrendIsTheLeastSquaresLine) {
  // Two stages after 1 h of earlier training: the first ends at 1 + 2 h, so the second's validations move by 3 h.
  std::vector<train::BudgetCurve> runs(2);
  runs[0].hours = {1.0};
  runs[0].end_hours = 2.0;
  runs[1].hours = {0.5, 3.0};
  runs[1].end_hours = 3.0;
  train::chain_budget_curves(runs, 1.0);
  EXPECT_EQ(runs[0].hours, (std::vector<double>{2.0}));
  EXPECT_EQ(runs[1].hours, (std::vector<double>{3.5, 6.0}));
  EXPECT_DOUBLE_EQ(runs[1].end_hours, 6.0);
  // Fitting from a step keeps that step's validations and the later ones, every field alike, and the run's end.
  runs[1].step = {100, 200};
  runs[1].recall = {0.5, 0.9};
  runs[1].rte_m = {0.3, 0.1};
  runs[1].rre_deg = {0.8, 0.4};
  runs[1].loss = {20, 18};
  runs[1].pairs = {40, 80};
  const auto later = train::validations_between(runs[1], 150);
  EXPECT_EQ(later.hours, (std::vector<double>{6.0}));
  EXPECT_EQ(later.step, (std::vector<double>{200}));
  EXPECT_EQ(later.recall, (std::vector<double>{0.9}));
  EXPECT_EQ(later.rte_m, (std::vector<double>{0.1}));
  EXPECT_EQ(later.rre_deg, (std::vector<double>{0.4}));
  EXPECT_EQ(later.loss, (std::vector<double>{18}));
  EXPECT_EQ(later.pairs, (std::vector<double>{80}));
  EXPECT_DOUBLE_EQ(later.end_hours, 6.0);
  EXPECT_EQ(train::validations_between(runs[1], 100).step.size(), 2u);
  // Up to step 150: the first alone, and the run ends there for the projection.
  const auto earlier = train::validations_between(runs[1], 0, 150);
  EXPECT_EQ(earlier.step, (std::vector<double>{100}));
  EXPECT_DOUBLE_EQ(earlier.end_hours, 3.5);

  // Points on y = 0.3 - 0.1 log10(h) at 1, 10, 100 h, plus a NaN (skipped): the line itself, no residual.
  const auto exact = train::fit_log_trend({1, 10, 100, 50}, {0.3, 0.2, 0.1, NAN});
  EXPECT_EQ(exact.points, 3u);
  EXPECT_NEAR(exact.intercept, 0.3, 1e-12);
  EXPECT_NEAR(exact.slope_per_decade, -0.1, 1e-12);
  EXPECT_NEAR(exact.residual_sd, 0.0, 1e-12);
  EXPECT_NEAR(exact.at(1000), 0.0, 1e-12);
  // By hand: u = log10 h = 0, 1, 2 with y = 1, 0, 1 -> slope 0, intercept 2/3; residuals 1/3, -2/3, 1/3 -> sd
  // sqrt((1/9 + 4/9 + 1/9) / (3 - 2)).
  const auto bent = train::fit_log_trend({1, 10, 100}, {1, 0, 1});
  EXPECT_NEAR(bent.slope_per_decade, 0.0, 1e-12);
  EXPECT_NEAR(bent.intercept, 2.0 / 3, 1e-12);
  EXPECT_NEAR(bent.residual_sd, std::sqrt(6.0 / 9), 1e-12);
  EXPECT_NEAR(bent.slope_se, std::sqrt(6.0 / 9) / std::sqrt(2.0), 1e-12);  // sum (u - 1)^2 = 2
  EXPECT_NEAR(exact.slope_se, 0.0, 1e-12);
  // A power law y = 0.2 h^-0.5 through 1, 100, 10000 h; the non-positive point is skipped.
  const auto power = train::fit_log_trend({1, 100, 10000, 5}, {0.2, 0.02, 0.002, 0.0}, true);
  EXPECT_EQ(power.points, 3u);
  EXPECT_NEAR(power.slope_per_decade, -0.5, 1e-12);
  EXPECT_NEAR(power.at(1e6), 0.0002, 1e-15);
  // Miss rates: 1 - recall + 0.5 / pairs; a validation without pairs has none.
  train::BudgetCurve run;
  run.recall = {1.0, 0.75, 0.5};
  run.pairs = {10, 4, NAN};
  const auto m = train::miss_rates(run);
  EXPECT_DOUBLE_EQ(m[0], 0.05);
  EXPECT_DOUBLE_EQ(m[1], 0.375);
  EXPECT_TRUE(std::isnan(m[2]));
  EXPECT_THROW(train::fit_log_trend({1, 2}, {0.1, 0.2}), Error);                    // too few points
  EXPECT_THROW(train::fit_log_trend({4, 4, 4}, {0.1, 0.2, 0.3}), Error);            // one training time
  EXPECT_THROW(train::fit_log_trend({1, 10, 100}, {0.1, -0.2, 0.3}, true), Error);  // 2 positive values
}

TEST(TrainDistributed, LauncherVariablesAreReadFromWhatTheCallerPasses) {
  // No WORLD_SIZE, or 1: not distributed.
  EXPECT_EQ(train::Distributed::from_variables([](const char*) -> const char* { return nullptr; }), nullptr);
  std::map<std::string, std::string> vars = {{"WORLD_SIZE", "1"}};
  auto get = [&vars](const char* name) -> const char* {
    const auto it = vars.find(name);
    return it == vars.end() ? nullptr : it->second.c_str();
  };
  EXPECT_EQ(train::Distributed::from_variables(get), nullptr);
  vars = {{"WORLD_SIZE", "2"}};
  EXPECT_NE(hdmnet::test::error_message([&] { train::Distributed::from_variables(get); }).find("RANK is not"),
            std::string::npos);
  vars = {{"WORLD_SIZE", "two"}};
  EXPECT_NE(hdmnet::test::error_message([&] { train::Distributed::from_variables(get); }).find("WORLD_SIZE='two'"),
            std::string::npos);
  vars = {{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"MASTER_PORT", "29x"}};
  EXPECT_NE(hdmnet::test::error_message([&] { train::Distributed::from_variables(get); }).find("MASTER_PORT='29x'"),
            std::string::npos);
}

// The worker of the distributed test (run as a child process with RANK / WORLD_SIZE set).
TEST(TrainDistributed, DISABLED_Worker) {
  const char* out = std::getenv("HDMNET_TEST_DDP_OUT");
  ASSERT_NE(out, nullptr);
  auto o = options(out, 1);  // one pair per rank and step
  o.freeze_batch_norm = true;
  train::Trainer t(o, train::Distributed::from_variables(std::getenv));
  EXPECT_TRUE(t.run());
}

TEST(TrainDistributed, TwoProcessesEqualOneOnTheCombinedBatch) {
  hdmnet::test::TempDir dir;
  dataset();  // simulate before the children start
  {
    auto o = options(dir.file("single"), 2);
    o.freeze_batch_norm = true;  // BatchNorm on batch statistics differs between 2 x 1 and 1 x 2 pairs
    train::Trainer t(o);
    ASSERT_TRUE(t.run());
  }
  std::random_device rd;
  const std::string port = std::to_string(20000 + rd() % 30000);
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  std::vector<pid_t> children;
  for (int rank = 0; rank < 2; ++rank) {
    std::vector<std::string> env = {"RANK=" + std::to_string(rank),
                                    "WORLD_SIZE=2",
                                    "MASTER_ADDR=127.0.0.1",
                                    "MASTER_PORT=" + port,
                                    "HDMNET_TEST_DDP_OUT=" + dir.file("ddp"),
                                    "HDMNET_SHARED_DIR=" + hdmnet::test::shared_dir()};
    for (char** e = environ; *e; ++e) env.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    std::string a0 = self, a1 = "--gtest_filter=TrainDistributed.DISABLED_Worker",
                a2 = "--gtest_also_run_disabled_tests";
    char* argv[] = {a0.data(), a1.data(), a2.data(), nullptr};
    pid_t pid;
    ASSERT_EQ(posix_spawn(&pid, self.c_str(), nullptr, nullptr, argv, envp.data()), 0);
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "a rank failed";
  }
  const std::string log = read_text(dir.file("ddp/train_log.jsonl"));
  EXPECT_NE(log.find("\"max_parameter_difference\":0.0"), std::string::npos) << log;  // identical replicas
  EXPECT_LT(max_difference(weights(dir.file("single/last.pt")), weights(dir.file("ddp/last.pt"))), 1e-5);
}
