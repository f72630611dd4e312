// hdmnet curves: validation recall and RTE of training runs against their training hours, in one picture.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>

#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/train/training_curves.h"

namespace hdmnet::cli {

namespace {

struct CurvesArgs {
  std::vector<std::string> runs;
  std::string out = "budget.png";
  bool lineage = false;
  double project = 0;
  double start_hours = 0;
  double fit_from_step = -1;
  double fit_to_step = std::numeric_limits<double>::infinity();
};

void add_curves_options(CLI::App* sub, CurvesArgs& a) {
  sub->add_option("runs", a.runs, "Run folders (each with train_log.jsonl); labelled by folder name")->required();
  sub->add_option("--out", a.out, "PNG to write")->capture_default_str();
  CLI::Option* lineage =
      sub->add_flag("--lineage", a.lineage,
                    "The runs are stages of one lineage, in order (each continued the previous one's weights): lay "
                    "them end to end on one cumulative hours axis");
  sub->add_option("--start-hours", a.start_hours,
                  "With --lineage: training hours before the first run drawn (earlier stages whose validations "
                  "are not comparable)")
      ->check(CLI::NonNegativeNumber)
      ->needs(lineage);
  sub->add_option("--project", a.project,
                  "Fit each validation metric of the last run against log10(training hours) and extrapolate it "
                  "to this many times the training time so far (an extrapolation, not a measurement)")
      ->check(CLI::Range(1.0, 1000.0));
  sub->add_option("--fit-from-step", a.fit_from_step,
                  "With --project: fit only the last run's validations from this step on (where its objective last "
                  "changed: a trend across a change of objective says nothing about compute)")
      ->check(CLI::NonNegativeNumber)
      ->needs("--project");
  sub->add_option("--fit-to-step", a.fit_to_step,
                  "With --project: and up to this step (the objective changed after it); the projection then starts "
                  "from that validation's hours")
      ->check(CLI::NonNegativeNumber)
      ->needs("--project");
}

// Each run's validations against its hours (laid end to end for a lineage), with a line of summary per run.
std::vector<train::BudgetCurve> read_curves(const CurvesArgs& a) {
  std::vector<train::BudgetCurve> curves;
  for (const auto& run : a.runs) {
    const std::filesystem::path dir(run);
    curves.push_back(train::read_budget_curve(
        (dir / "train_log.jsonl").string(),
        dir.filename().empty() ? dir.parent_path().filename().string() : dir.filename().string()));
  }
  if (a.lineage) train::chain_budget_curves(curves, a.start_hours);
  for (const auto& c : curves) {
    std::printf("%s: %zu validations, hours %.2f to %.2f", c.label.c_str(), c.hours.size(),
                c.hours.empty() ? 0.0 : c.hours.front(), c.end_hours);
    if (!c.hours.empty())
      std::printf(", last: step %.0f, recall %.3f, RTE %.3f m, RRE %.3f deg", c.step.back(), c.recall.back(),
                  c.rte_m.back(), c.rre_deg.back());
    std::printf("\n");
  }
  return curves;
}

// One metric's row of the trend table: its fit against log10(hours), or why it cannot be fitted (e.g. no successful
// pair, so no RTE); the other metrics go on.
std::optional<train::LogTrend> print_trend_row(const char* name, const std::vector<double>& hours,
                                               const std::vector<double>& y, bool power_law, double now, double later) {
  try {
    const auto t = train::fit_log_trend(hours, y, power_law);
    const double lo = t.slope_per_decade - 2 * t.slope_se, hi = t.slope_per_decade + 2 * t.slope_se;
    if (power_law)
      std::printf("| %s | power law | %.4f | %.4f | x%.3f | x%.3g to x%.3g | x%.2f | %zu |\n", name, t.at(now),
                  t.at(later), std::pow(10.0, t.slope_per_decade), std::pow(10.0, lo), std::pow(10.0, hi),
                  std::pow(10.0, t.residual_sd), t.points);
    else
      std::printf("| %s | log-linear | %.4f | %.4f | %+.4f | %+.3g to %+.3g | %.4f | %zu |\n", name, t.at(now),
                  t.at(later), t.slope_per_decade, lo, hi, t.residual_sd, t.points);
    return t;
  } catch (const Error& e) {
    std::printf("| %s | not fitted: %s | | | | | | |\n", name, e.what());
    return std::nullopt;
  }
}

// --project: the last run's validations fitted against log10(training hours), printed as a table and drawn as a
// trend line to `project` times its hours.
train::TrendLine project_trend(const CurvesArgs& a, const train::BudgetCurve& run) {
  const auto last = train::validations_between(run, std::max(0.0, a.fit_from_step), a.fit_to_step);
  if (last.hours.size() < 3)
    throw Error("--project fits the validations of the last run, " + a.runs.back() + ", which has " +
                std::to_string(last.hours.size()) +
                (a.fit_from_step >= 0 ? " from step " + std::to_string(static_cast<long long>(a.fit_from_step)) : "") +
                " (3 needed)");
  const double now = last.end_hours, later = a.project * now;
  std::printf("\ntrend of %s's validations", last.label.c_str());
  if (a.fit_from_step >= 0) std::printf(" from step %.0f", a.fit_from_step);
  if (std::isfinite(a.fit_to_step)) std::printf(" to step %.0f", a.fit_to_step);
  std::printf(" against training hours (%s; hours %.2f to %.2f), extrapolated:\n",
              a.lineage ? "the lineage's" : "the run's own", last.hours.front(), last.hours.back());
  // The slope's range, slope +- 2 standard errors, says how much an extrapolation from a short span of hours is worth
  // (validations scatter; neighbouring ones are not independent, so it is optimistic).
  std::printf(
      "| metric | fit | fitted at %.1f h | at %.0f h (x%g) | factor per 10x hours | the same, slope +- 2 s.e. | sd "
      "about the fit | points |\n|---|---|---|---|---|---|---|---|\n",
      now, later, a.project);
  train::TrendLine trend;
  trend.label = "trend of " + last.label;
  const std::vector<double> misses = train::miss_rates(last);
  trend.miss_rate = print_trend_row("miss rate (1 - recall + 0.5 / pairs)", last.hours, misses, true, now, later);
  trend.rte_m = print_trend_row("RTE (m)", last.hours, last.rte_m, true, now, later);
  print_trend_row("RRE (deg)", last.hours, last.rre_deg, true, now, later);
  print_trend_row("validation loss", last.hours, last.loss, false, now, later);
  trend.miss_offset = misses.empty() || !std::isfinite(misses.back()) ? 0.0 : 0.5 / last.pairs.back();
  trend.from_hours = now;
  for (double h : last.hours)
    if (h > 0) {
      trend.from_hours = h;
      break;
    }
  trend.to_hours = later;
  return trend;
}

}  // namespace

Command add_curves_command(CLI::App& app) {
  auto a = std::make_shared<CurvesArgs>();
  CLI::App* sub = app.add_subcommand("curves",
                                     "Plot the validation recall and RTE of training runs against training "
                                     "hours (an equal-budget comparison)");
  add_curves_options(sub, *a);
  return {sub, [a] {
            const std::vector<train::BudgetCurve> curves = read_curves(*a);
            std::optional<train::TrendLine> trend;
            if (a->project > 0) trend = project_trend(*a, curves.back());
            train::write_budget_png(a->out, curves, trend ? &*trend : nullptr);
            std::printf("wrote %s\n", a->out.c_str());
            return 0;
          }};
}

}  // namespace hdmnet::cli
