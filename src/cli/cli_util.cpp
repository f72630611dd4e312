#include "cli_util.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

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

std::string resolve_model(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("HDMNET_MODEL"); env && *env) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path bin = exe.parent_path();
  return model::find_shipped_model({bin / ".." / ".." / "models", bin / ".." / "share" / "hdmnet" / "models"});
}

}  // namespace hdmnet::cli
