// hdmnet calibrate: the validity threshold of a model, chosen on simulated validation pairs and stored with it; with
// --verification, the verification's thresholds too (methods/verification.h), measured on the same pairs and on a
// share of them with the source turned.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/eval/calibration.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/methods/verification.h"
#include "hdmnet/model/hdmnet_registration.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

namespace {

// The verification's thresholds for the model of `base` (evaluated with verify=measure into base.out_dir, its
// records `records`): the same pairs again, every `turned_every`-th with the source turned by each of `turns`, into
// base.out_dir/turned_YAW, then calibrate_verification over all of them for the tests named in `tests` ("auto":
// tests_misfitting), the others at the shipped thresholds (VerificationOptions::calibrated). Returns the metadata
// object (a threshold that declines nothing is left out: JSON holds no infinity).
nlohmann::json calibrate_verification_thresholds(const EvalOptions& base, std::vector<PairRecord> records,
                                                 double min_confidence, const std::vector<double>& turns,
                                                 int turned_every, double max_declined,
                                                 const std::vector<std::string>& tests) {
  for (double yaw : turns) {
    EvalOptions t = base;
    t.source_yaw_deg = yaw;
    t.shard_index = 0;
    t.shard_count = turned_every;
    char name[64];
    std::snprintf(name, sizeof name, "turned_%g", yaw);
    t.out_dir = (fs::path(base.out_dir) / name).string();
    t.title = base.title + ", source turned by " + std::string(name + 7) + " deg";
    run_evaluation(t, default_method_registry());
    auto turned = read_pairs_csv((fs::path(t.out_dir) / "pairs.csv").string()).records;
    records.insert(records.end(), turned.begin(), turned.end());
  }
  const VerificationThresholds fixed = VerificationOptions::calibrated();
  const std::vector<std::string> chosen_tests =
      tests == std::vector<std::string>{"auto"}
          ? tests_misfitting(records, "hdmnet", base.criteria, min_confidence, fixed, max_declined)
          : tests;
  const VerificationCalibration v =
      calibrate_verification(records, "hdmnet", base.criteria, min_confidence, max_declined, chosen_tests, fixed);
  std::string chosen;
  for (const std::string& t : chosen_tests) chosen += (chosen.empty() ? "" : ", ") + t;
  if (chosen.empty()) chosen = "no test";
  char description[400];
  std::snprintf(description, sizeof description,
                "%s calibrated on %zu estimates of %s, sequences %s (every %d-th pair also turned by %zu yaws), the "
                "other tests at the shipped thresholds: %zu of %zu failures left valid, %zu of the %zu successes the "
                "confidence keeps declined",
                chosen.c_str(), v.estimates, base.data.root.c_str(), base.data.sequences.c_str(), turned_every,
                turns.size(), v.failures_valid, v.failures, v.successes_declined, v.successes_kept);
  nlohmann::json j = {{"estimates", v.estimates},
                      {"failures", v.failures},
                      {"failures_valid", v.failures_valid},
                      {"successes_kept", v.successes_kept},
                      {"successes_declined", v.successes_declined},
                      {"max_success_declined", max_declined},
                      {"turns_deg", turns},
                      {"turned_every", turned_every},
                      {"calibrated_tests", chosen_tests},
                      {"data", base.data.root + " " + base.data.sequences},
                      {"description", description}};
  for (const VerificationThreshold& th : kVerificationThresholds)
    if (v.*th.value != VerificationThresholds{}.*th.value) j[th.name] = v.*th.value;
  return j;
}

// The command's options (defaults: sequences 06-07, every core).
struct CalibrateArgs {
  EvalOptions o;
  std::string model, out_model;
  double max_success_declined = 0.05;
  bool verification = false;
  std::vector<double> turns = {30, 60, 90, 120, 150, 180};
  int turned_every = 8;
  std::vector<std::string> verification_tests = {"auto"};
  double max_verified_declined = 0.02;
  int fine_passes = 0;
};

// The validity metadata of a model: its confidence threshold `c`, chosen on the pairs of `o`.
nlohmann::json validity_metadata(const ConfidenceCalibration& c, const EvalOptions& o, double max_success_declined) {
  char description[256];
  std::snprintf(description, sizeof description,
                "calibrated on %zu simulated validation pairs of %s, sequences %s: declines %zu of %zu "
                "failures and %zu of %zu successes",
                c.pairs, o.data.root.c_str(), o.data.sequences.c_str(), c.failures_declined, c.failures,
                c.successes_declined, c.pairs - c.failures);
  return {{"min_confidence", c.min_confidence},
          {"accept_confidence", c.accept_confidence},  // the robust mode's bar (calibration.h)
          {"pairs", c.pairs},
          {"failures", c.failures},
          {"failures_declined", c.failures_declined},
          {"successes_declined", c.successes_declined},
          {"criterion", "most failures declined, at most this share of successes declined"},
          {"max_success_declined", max_success_declined},
          {"data", o.data.root + " " + o.data.sequences},
          {"description", description}};
}

// Declares the options of `hdmnet calibrate` into `a`.
CLI::App* add_calibrate_options(CLI::App& app, CalibrateArgs& a) {
  a.o.data.sequences = "06-07";
  a.o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  CLI::App* sub = app.add_subcommand(
      "calibrate",
      "Choose the confidence below which HDMNet declines a registration (valid = false), on simulated validation "
      "pairs, and write it into a copy of the checkpoint (with --verification, the verification's thresholds too)");
  sub->add_option("--model", a.model, "Checkpoint to calibrate (default: the shipped model)");
  sub->add_option("--root", a.o.data.root, "KITTI-layout dataset of validation pairs (simulated: hdmnet simulate)")
      ->required();
  sub->add_option("--sequences", a.o.data.sequences, "Validation sequences")->capture_default_str();
  sub->add_option("--gap", a.o.data.gap, "Pairs (i, i+gap)")->capture_default_str();
  sub->add_option("--min-gap", a.o.data.min_gap, "Pairs at every spacing from this to --gap")
      ->check(CLI::PositiveNumber);
  sub->add_option("--limit", a.o.limit, "The first N pairs only (0 = all)")->capture_default_str();
  sub->add_option("--out", a.o.out_dir, "Folder for the evaluation of the pairs, calibration.json and .png (rewritten)")
      ->required();
  sub->add_option("--write-model", a.out_model,
                  "Where to write the calibrated checkpoint (may be --model itself: it is replaced atomically)")
      ->required();
  sub->add_option("--max-success-declined", a.max_success_declined,
                  "Share of the validation pairs' good registrations that may be declined (the threshold then "
                  "declines as many failures as it can)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  CLI::Option* verification =
      sub->add_flag("--verification", a.verification,
                    "Calibrate the verification's thresholds for this model too (overlap, slip, turn, constraint), on "
                    "the same pairs and on every --turned-every-th of them with the source turned by each of --turns");
  sub->add_option("--turns", a.turns, "Yaws (degrees) the source is turned by for --verification")
      ->delimiter(',')
      ->check(CLI::Range(-360.0, 360.0))
      ->needs(verification)
      ->capture_default_str();
  sub->add_option("--verification-tests", a.verification_tests,
                  "The tests whose thresholds --verification chooses (overlap, slip, turn, constraint), the others "
                  "keeping the shipped thresholds; auto: those whose shipped threshold alone declines more than "
                  "--max-verified-declined of the successes")
      ->delimiter(',')
      ->check(CLI::IsMember({"auto", "overlap", "slip", "turn", "constraint"}))
      ->needs(verification)
      ->capture_default_str();
  sub->add_option("--turned-every", a.turned_every, "Every N-th pair is registered turned, for --verification")
      ->check(CLI::PositiveNumber)
      ->needs(verification)
      ->capture_default_str();
  sub->add_option("--max-verified-declined", a.max_verified_declined,
                  "Share of the good registrations the confidence keeps that the verification may decline")
      ->check(CLI::Range(0.0, 1.0))
      ->needs(verification)
      ->capture_default_str();
  sub->add_option("--fine-passes", a.fine_passes,
                  "Passes of the fine layers the model runs from now on, stored with it and calibrated with (0: keep "
                  "the model's own)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--threads", a.o.threads, "LibTorch threads")->capture_default_str();
  sub->add_option("--seed", a.o.seed, "Sampling seed")->capture_default_str();

  return sub;
}

// Evaluates the pairs, chooses the thresholds and writes the calibrated checkpoint and its files.
int run_calibrate(const CalibrateArgs& a) {
  const auto& tests = a.verification_tests;
  if (tests.size() > 1 && std::find(tests.begin(), tests.end(), "auto") != tests.end())
    throw Error("calibrate: --verification-tests auto stands alone (or name the tests)");
  std::vector<double> yaws = a.turns;
  std::sort(yaws.begin(), yaws.end());
  if (std::adjacent_find(yaws.begin(), yaws.end()) != yaws.end()) throw Error("calibrate: --turns names a yaw twice");
  configure_libraries(a.o.threads);
  const std::string model = resolve_model(a.model);
  if (model.empty()) throw Error("calibrate: no model given and no shipped model found");
  if (!model::checkpoint_is_trained(model))
    throw Error("calibrate: " + model + " is not a trained model: its confidence means nothing");
  EvalOptions o = a.o;
  o.methods = {"hdmnet"};
  // Decline nothing yet: the network alone, its verification measured (declining nothing) only when it is to be
  // calibrated too.
  o.method_options = {
      {"hdmnet.model", model}, {"hdmnet.min_confidence", "0"}, {"hdmnet.verify", a.verification ? "measure" : "off"}};
  if (a.fine_passes > 0) o.method_options["hdmnet.fine_passes"] = std::to_string(a.fine_passes);
  o.preprocess.num_points = 16384;
  // --write-model is usually --model itself, so the model's fingerprint changes with every calibration:
  // the evaluation of the pairs starts afresh each time instead of refusing to resume.
  o.overwrite = true;
  o.title = "calibration, sequences " + o.data.sequences;
  const EvalReport report = run_evaluation(o, default_method_registry());
  const auto records = read_pairs_csv((fs::path(o.out_dir) / "pairs.csv").string()).records;
  const ConfidenceCalibration c = calibrate_min_confidence(records, "hdmnet", o.criteria, a.max_success_declined);
  const nlohmann::json validity = validity_metadata(c, o, a.max_success_declined);
  std::string calibrated = model;
  if (a.fine_passes > 0) {
    model::write_checkpoint_with_metadata(model, a.out_model, model::kFinePassesMetadataKey,
                                          std::to_string(a.fine_passes));
    calibrated = a.out_model;
  }
  model::write_checkpoint_with_metadata(calibrated, a.out_model, model::kValidityMetadataKey, validity.dump());
  const std::string json_path = (fs::path(o.out_dir) / "calibration.json").string();
  const std::string png_path = (fs::path(o.out_dir) / "calibration.png").string();
  io::write_file_atomically(json_path, validity.dump(2) + "\n");
  write_calibration_png(png_path, c, "HDMNet confidence on " + std::to_string(c.pairs) + " validation pairs");
  std::string verification_path;
  if (a.verification) {
    verification_path = (fs::path(o.out_dir) / "verification.json").string();
    const nlohmann::json v = calibrate_verification_thresholds(o, records, c.min_confidence, a.turns, a.turned_every,
                                                               a.max_verified_declined, a.verification_tests);
    model::write_checkpoint_with_metadata(a.out_model, a.out_model, model::kVerificationMetadataKey, v.dump());
    io::write_file_atomically(verification_path, v.dump(2) + "\n");
    std::printf("verification: %s\n", v.at("description").get<std::string>().c_str());
  }
  if (!a.verification && !model::model_metadata_numbers(a.out_model, model::kVerificationMetadataKey).empty())
    std::fprintf(stderr,
                 "calibrate: warning: %s keeps the verification thresholds it had, chosen with its earlier "
                 "calibration; choose them again with --verification\n",
                 a.out_model.c_str());
  std::printf("%s\n", report.table_markdown.c_str());
  std::printf("min_confidence = %.6g: %s\n", c.min_confidence, validity.at("description").get<std::string>().c_str());
  std::printf("accept_confidence = %.6g: the median confidence of the successes (the robust mode's bar)\n",
              c.accept_confidence);
  std::printf("wrote %s (model), %s, %s%s%s\n", a.out_model.c_str(), json_path.c_str(), png_path.c_str(),
              verification_path.empty() ? "" : ", ", verification_path.c_str());
  return 0;
}

}  // namespace

Command add_calibrate_command(CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  return {add_calibrate_options(app, *a), [a] { return run_calibrate(*a); }};
}

}  // namespace hdmnet::cli
