// Each subcommand registers itself on the top-level CLI11 app and returns the callback that runs it.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace hdmnet::cli {

/// A registered subcommand and what runs it once parsing succeeded (returning the process exit code).
struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

Command add_info_command(CLI::App& app);
Command add_convert_command(CLI::App& app);
Command add_demo_command(CLI::App& app);
Command add_register_command(CLI::App& app);
Command add_visualize_command(CLI::App& app);
Command add_train_command(CLI::App& app);
Command add_curves_command(CLI::App& app);
Command add_simulate_command(CLI::App& app);
Command add_pairs_command(CLI::App& app);
Command add_eval_command(CLI::App& app);
Command add_eval_merge_command(CLI::App& app);
Command add_eval_compare_command(CLI::App& app);
Command add_calibrate_command(CLI::App& app);
Command add_verification_command(CLI::App& app);

}  // namespace hdmnet::cli
