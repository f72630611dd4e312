// hdmnet verification: the verification's thresholds chosen on result folders of `hdmnet eval` run with
// `--method-option METHOD.verify=measure`, and the valid flag they give (or the flag as recorded), scored per folder
// and method or per set and yaw.
#include <cmath>
#include <cstdio>
#include <memory>

#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/eval/calibration.h"
#include "hdmnet/eval/flag_report.h"

namespace hdmnet::cli {

namespace {

struct VerificationArgs {
  std::vector<std::string> folders;
  std::vector<std::string> methods;
  double max_success_declined = 0.02;
  std::vector<double> thresholds;
  bool as_recorded = false, by_yaw = false;
};

// The thresholds to score with: given, neutral (the flag as the evaluation recorded it), or chosen on the folders.
VerificationThresholds thresholds_to_score(const VerificationArgs& a, const std::vector<FolderRecords>& folders) {
  VerificationThresholds th;
  if (a.as_recorded) {
    std::printf("the valid flag as recorded\n");
    return th;
  }
  if (!a.thresholds.empty()) {
    th.min_overlap = a.thresholds[0];
    th.max_slip_ratio = a.thresholds[1];
    th.max_turn_ratio = a.thresholds[2];
    th.min_constraint = a.thresholds[3];
  } else {
    const std::vector<const PairRecord*> rows = all_records(folders);
    th = choose_verification_thresholds(
        rows, {}, [](const PairRecord& r) { return !r.valid; }, a.max_success_declined);
    std::printf(
        "chosen on %zu estimates of %zu folders (the tests decline at most %.0f%% of the successes the method kept "
        "valid):\n",
        rows.size(), folders.size(), 100.0 * a.max_success_declined);
  }
  std::printf("  min_overlap %.4f  max_slip_ratio %.4f  max_turn_ratio %.4f  min_constraint %.4f\n", th.min_overlap,
              th.max_slip_ratio, th.max_turn_ratio, th.min_constraint);
  return th;
}

}  // namespace

Command add_verification_command(CLI::App& app) {
  auto a = std::make_shared<VerificationArgs>();
  CLI::App* sub = app.add_subcommand(
      "verification",
      "Choose the verification's thresholds on result folders of `hdmnet eval` run with --method-option "
      "METHOD.verify=measure, and score the valid flag they give: wrong results left valid, correct ones declined");
  sub->add_option("folders", a->folders, "Result folders (each with pairs.csv)")->required();
  sub->add_option("--methods", a->methods, "Methods to count (default: every method)")->delimiter(',');
  sub->add_option("--max-success-declined", a->max_success_declined,
                  "Share of the successes the method kept valid that the tests may decline")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  CLI::Option* given = sub->add_option("--thresholds", a->thresholds,
                                       "min_overlap,max_slip_ratio,max_turn_ratio,min_constraint: score these "
                                       "instead of choosing")
                           ->delimiter(',')
                           ->expected(4);
  sub->add_flag("--as-recorded", a->as_recorded,
                "Score the valid flag as the evaluation recorded it (a run with the verification on)")
      ->excludes(given);
  sub->add_flag("--by-yaw", a->by_yaw, "Folders named SET/yawDEG: one row per set and method, one column per yaw");
  return {sub, [a] {
            const std::vector<FolderRecords> folders = read_verified_folders(a->folders, a->methods);
            if (all_records(folders).empty()) throw Error("verification: no estimates in the folders given");
            const VerificationThresholds th = thresholds_to_score(*a, folders);
            std::printf("\n%s",
                        a->by_yaw ? flag_tables_by_yaw(folders, {}, th).c_str() : flag_table(folders, {}, th).c_str());
            return 0;
          }};
}

}  // namespace hdmnet::cli
