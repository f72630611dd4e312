#include "cli_util.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/model/hdmnet_registration.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

std::string find_shared_dir() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("HDMNET_SHARED_DIR")) candidates.emplace_back(env);
  candidates.push_back(fs::current_path() / ".." / "shared");
  candidates.push_back(fs::current_path() / "shared");
  std::error_code ec;
  // build/bin/hdmnet -> <checkout>/../shared
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path() / ".." / ".." / ".." / "shared");
  for (const auto& c : candidates)
    if (fs::exists(c / "data" / "kitti00", ec)) return fs::weakly_canonical(c, ec).string();
  return {};
}

namespace {
// Where the shipped models are for this binary: models/ of the checkout, or share/hdmnet/models/ when installed.
std::vector<fs::path> shipped_model_dirs() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path bin = exe.parent_path();
  return {bin / ".." / ".." / "models", bin / ".." / "share" / "hdmnet" / "models"};
}
}  // namespace

std::string resolve_model(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("HDMNET_MODEL"); env && *env) return env;
  return model::find_shipped_model(shipped_model_dirs());
}

std::string resolve_sensor_model(const std::string& sensor) {
  const std::vector<fs::path> dirs = shipped_model_dirs();
  const std::string path = model::find_shipped_model(dirs, model::shipped_model_name(sensor));
  if (!path.empty()) return path;
  std::set<std::string> shipped;
  std::error_code ec;
  for (const fs::path& d : dirs)
    for (const auto& e : fs::directory_iterator(d, ec)) {
      const std::string f = e.path().filename().string();
      if (f.rfind("hdmnet_", 0) == 0 && e.path().extension() == ".pt") shipped.insert(f);
    }
  std::string list;
  for (const std::string& f : shipped) list += (list.empty() ? "" : ", ") + f;
  throw Error("--sensor " + sensor + ": no model for it is shipped (" + model::shipped_model_name(sensor) +
              "; shipped: " + (list.empty() ? "none" : list) +
              "); make one with scripts/train_for_sensor.sh and give it with --model");
}

std::string with_flags(const std::string& message, const CLI::App& command) {
  // Fields whose flag is not --NAME.
  static const std::map<std::string, std::string> kFlagOf = {
      {"out_dir", "--out"},
      {"init_checkpoint", "--init"},
      {"val_data", "--val-sequences"},
      {"double_matching", "--no-double-matching"},
      {"sparse_to_denser", "--no-sparse-to-denser"},
      {"feature_similarity", "--no-feature-similarity"},
      {"mask", "--no-mask"},
      {"hregnet_mode", "--hregnet"},
  };
  // A field name between backquotes (other backquoted text, such as a command, has spaces or capitals).
  static const std::regex kField("`([a-z][a-z0-9_]*)`");
  std::string out;
  std::size_t pos = 0;
  for (auto m = std::sregex_iterator(message.begin(), message.end(), kField); m != std::sregex_iterator(); ++m) {
    const std::string name = (*m)[1];
    std::string flag = "--" + name;
    std::replace(flag.begin(), flag.end(), '_', '-');
    if (const auto it = kFlagOf.find(name); it != kFlagOf.end()) flag = it->second;
    const auto at = static_cast<std::size_t>(m->position());
    out += message.substr(pos, at - pos) + (command.get_option_no_throw(flag) ? flag : m->str());
    pos = at + m->str().size();
  }
  return out + message.substr(pos);
}

}  // namespace hdmnet::cli
