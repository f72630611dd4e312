// hdmnet curves: validation recall and RTE of training runs against their training hours, in one picture.
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "hdmnet/train/training_curves.h"

namespace hdmnet::cli {

Command add_curves_command(CLI::App& app) {
  struct Args {
    std::vector<std::string> runs;
    std::string out = "budget.png";
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("curves",
                                     "Plot the validation recall and RTE of training runs against training "
                                     "hours (an equal-budget comparison)");
  sub->add_option("runs", a->runs, "Run folders (each with train_log.jsonl); labelled by folder name")->required();
  sub->add_option("--out", a->out, "PNG to write")->capture_default_str();
  return {sub, [a] {
            std::vector<train::BudgetCurve> curves;
            for (const auto& run : a->runs) {
              const std::filesystem::path dir(run);
              curves.push_back(train::read_budget_curve(
                  (dir / "train_log.jsonl").string(),
                  dir.filename().empty() ? dir.parent_path().filename().string() : dir.filename().string()));
              const auto& c = curves.back();
              std::printf("%s: %zu validations over %.2f h", c.label.c_str(), c.hours.size(),
                          c.hours.empty() ? 0.0 : c.hours.back());
              if (!c.hours.empty())
                std::printf(", last: step %.0f, recall %.3f, RTE %.3f m, RRE %.3f deg", c.step.back(), c.recall.back(),
                            c.rte_m.back(), c.rre_deg.back());
              std::printf("\n");
            }
            train::write_budget_png(a->out, curves);
            std::printf("wrote %s\n", a->out.c_str());
            return 0;
          }};
}

}  // namespace hdmnet::cli
