// hdmnet: register, simulate, evaluate and train LiDAR registration from the command line.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/version.h"
#include "hdmnet_revision.h"

namespace {
// `hdmnet --version`: the release, the commit it was built from and the model a plain `hdmnet register` would use.
std::string version_text() {
  std::string text = std::string("hdmnet ") + HDMNET_VERSION + "\nsource revision: " + HDMNET_SOURCE_REVISION;
  const char* env = std::getenv("HDMNET_MODEL");
  const std::string what = env && *env ? "\nmodel ($HDMNET_MODEL): " : "\nshipped model: ";
  const std::string model = hdmnet::cli::resolve_model("");
  if (model.empty()) return text + what + "none found (models/hdmnet_kitti.pt)";
  try {
    return text + what + model + " (" + hdmnet::model::model_id(model) + ")";
  } catch (const hdmnet::Error& e) {
    return text + what + model + " cannot be read: " + e.what();
  }
}
}  // namespace

int main(int argc, char** argv) {
  // Fresh pages cost ~3.5 ms/MB to touch on this class of machine: keep freed memory in the heap for reuse
  // instead of returning it to the kernel (docs/design/model.md "Performance").
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);

  CLI::App app{"hdmnet: large-scale outdoor LiDAR registration with HDMNet (Xue, Lu, Chen, WACV 2024)"};
  app.set_version_flag("--version", version_text, "Print the version, the source revision and the shipped model's id");
  app.require_subcommand(1);

  const std::vector<hdmnet::cli::Command> commands = {
    hdmnet::cli::add_info_command(app),
    hdmnet::cli::add_convert_command(app),
#if !HDMNET_TRAIN_ONLY
    hdmnet::cli::add_demo_command(app),
#endif
    hdmnet::cli::add_register_command(app),
#if !HDMNET_TRAIN_ONLY
    hdmnet::cli::add_visualize_command(app),
#endif
    hdmnet::cli::add_train_command(app),
    hdmnet::cli::add_curves_command(app),
#if !HDMNET_TRAIN_ONLY  // these need the simulator (Embree), Open3D or the evaluator
    hdmnet::cli::add_simulate_command(app),
    hdmnet::cli::add_pairs_command(app),
    hdmnet::cli::add_eval_command(app),
    hdmnet::cli::add_eval_merge_command(app),
    hdmnet::cli::add_eval_compare_command(app),
    hdmnet::cli::add_calibrate_command(app),
    hdmnet::cli::add_verification_command(app),
#endif
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  for (const auto& command : commands) {
    if (!command.app->parsed()) continue;
    try {
      return command.run();
    } catch (const hdmnet::Error& e) {  // the library names options by their fields: show them as this command's flags
      std::cerr << "hdmnet: error: " << hdmnet::cli::with_flags(e.what(), *command.app) << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "hdmnet: internal error: " << e.what() << "\n";
      return 2;
    }
  }
  return 0;
}
