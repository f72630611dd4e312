#include "hdmnet/eval/flag_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "hdmnet/core/error.h"
#include "hdmnet/eval/calibration.h"

namespace hdmnet {

namespace fs = std::filesystem;

std::vector<FolderRecords> read_verified_folders(const std::vector<std::string>& folders,
                                                 const std::vector<std::string>& methods) {
  std::set<std::string> names;
  for (const std::string& f : folders) {
    std::string n = fs::path(f).lexically_normal().string();
    while (n.size() > 1 && n.back() == '/') n.pop_back();
    names.insert(n);
  }
  std::vector<FolderRecords> out;
  for (const std::string& folder : names) {
    const std::string path = (fs::path(folder) / "pairs.csv").string();
    if (!fs::exists(path)) throw FileError(path, "no such file (a folder written by hdmnet eval)");
    PairsCsvContent content = read_pairs_csv(path);
    if (content.layout != PairsCsvLayout::kCurrent)
      throw FileError(path, "no verification columns (evaluate with --method-option METHOD.verify=measure)");
    FolderRecords fr{folder, {}};
    for (PairRecord& r : content.records)
      if (r.has_estimate && (methods.empty() || std::find(methods.begin(), methods.end(), r.method) != methods.end()))
        fr.records.push_back(std::move(r));
    out.push_back(std::move(fr));
  }
  return out;
}

std::vector<const PairRecord*> all_records(const std::vector<FolderRecords>& folders) {
  std::vector<const PairRecord*> rows;
  for (const auto& f : folders)
    for (const auto& r : f.records) rows.push_back(&r);
  return rows;
}

double FlagScore::precision() const {
  const std::size_t caught = failures - failures_valid, declined = caught + successes_declined;
  return declined ? static_cast<double>(caught) / static_cast<double>(declined)
                  : std::numeric_limits<double>::quiet_NaN();
}

double FlagScore::recall() const {
  return failures ? static_cast<double>(failures - failures_valid) / static_cast<double>(failures)
                  : std::numeric_limits<double>::quiet_NaN();
}

FlagScore score_flag(const std::vector<const PairRecord*>& rows, const geometry::SuccessCriteria& criteria,
                     const VerificationThresholds& thresholds) {
  FlagScore s;
  for (const PairRecord* r : rows) {
    ++s.estimates;
    const bool valid = r->valid && passes_verification(*r, thresholds);
    if (!criteria.met(r->rte_m, r->rre_deg)) {
      ++s.failures;
      s.failures_valid += valid;
    } else {
      ++s.successes;
      s.successes_declined += !valid;
    }
  }
  return s;
}

namespace {

std::string percent(double x) {
  if (std::isnan(x)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100.0 * x);
  return buf;
}

std::string count_of(std::size_t a, std::size_t b, bool with_share) {
  std::string out = std::to_string(a) + " of " + std::to_string(b);
  if (with_share && b) {
    char buf[32];
    std::snprintf(buf, sizeof buf, " (%.1f%%)", 100.0 * static_cast<double>(a) / static_cast<double>(b));
    out += buf;
  }
  return out;
}

using Rows = std::vector<const PairRecord*>;

// A folder's set and yaw: SET/yawDEG, or the folder's own name at yaw 0.
std::pair<std::string, int> set_and_yaw(const std::string& folder) {
  const fs::path p(folder);
  const std::string tail = p.filename().string();
  if (tail.rfind("yaw", 0) != 0) return {tail, 0};
  return {p.parent_path().filename().string(), std::stoi(tail.substr(3))};
}

}  // namespace

std::string flag_table(const std::vector<FolderRecords>& folders, const geometry::SuccessCriteria& criteria,
                       const VerificationThresholds& thresholds) {
  std::string out =
      "| results | method | estimates | failures | failures valid | successes declined | precision | recall |\n"
      "|---|---|---:|---:|---:|---:|---:|---:|\n";
  auto row = [&](const std::string& folder, const std::string& method, const std::vector<const PairRecord*>& rows) {
    const FlagScore s = score_flag(rows, criteria, thresholds);
    out += "| " + folder + " |" + (method.empty() ? "" : " " + method) + " | " + std::to_string(s.estimates) + " | " +
           std::to_string(s.failures) + " | " + std::to_string(s.failures_valid) + " | " +
           count_of(s.successes_declined, s.successes, false) + " | " + percent(s.precision()) + " | " +
           percent(s.recall()) + " |\n";
  };
  std::map<std::pair<std::string, std::string>, Rows> groups;  // (folder, method), in that order
  for (const auto& f : folders)
    for (const auto& r : f.records) groups[{f.folder, r.method}].push_back(&r);
  for (const auto& [key, rows] : groups) row(key.first, key.second, rows);
  row("all", "", all_records(folders));
  return out;
}

std::string flag_tables_by_yaw(const std::vector<FolderRecords>& folders, const geometry::SuccessCriteria& criteria,
                               const VerificationThresholds& thresholds) {
  // Each record once into its (set, method) group and its yaw.
  std::set<int> yaws;
  std::map<std::pair<std::string, std::string>, std::map<int, Rows>> groups;
  Rows all0;  // every set and method at yaw 0
  for (const auto& f : folders) {
    const auto [set, yaw] = set_and_yaw(f.folder);
    for (const auto& r : f.records) {
      yaws.insert(yaw);
      groups[{set, r.method}][yaw].push_back(&r);
      if (yaw == 0) all0.push_back(&r);
    }
  }
  std::string out =
      "Each cell: wrong results reported valid / failures; correct results declined / successes.\n\n| set | mode |";
  for (int y : yaws) out += " " + std::to_string(y) + "° |";
  out += "\n|---|---|";
  for (std::size_t k = 0; k < yaws.size(); ++k) out += "---:|";
  out += "\n";
  for (const auto& [key, by_yaw] : groups) {
    out += "| " + key.first + " | " + key.second + " |";
    for (int y : yaws) {
      const auto it = by_yaw.find(y);
      if (it == by_yaw.end()) {
        out += "  |";
        continue;
      }
      const FlagScore s = score_flag(it->second, criteria, thresholds);
      out += " " + std::to_string(s.failures_valid) + "/" + std::to_string(s.failures) + "; " +
             std::to_string(s.successes_declined) + "/" + std::to_string(s.successes) + " |";
    }
    out += "\n";
  }
  out +=
      "\n| set | mode | estimates | failures | wrong and valid | precision | recall | correct declined, yaw 0 | "
      "correct declined, all yaws |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
  auto row = [&](const std::string& set, const std::string& method, const Rows& rows, const Rows& rows0) {
    const FlagScore s = score_flag(rows, criteria, thresholds), s0 = score_flag(rows0, criteria, thresholds);
    out += "| " + set + " | " + method + " | " + std::to_string(s.estimates) + " | " + std::to_string(s.failures) +
           " | " + std::to_string(s.failures_valid) + " | " + percent(s.precision()) + " | " + percent(s.recall()) +
           " | " + count_of(s0.successes_declined, s0.successes, true) + " | " +
           count_of(s.successes_declined, s.successes, true) + " |\n";
  };
  for (const auto& [key, by_yaw] : groups) {
    Rows rows;
    for (const auto& [yaw, r] : by_yaw) rows.insert(rows.end(), r.begin(), r.end());
    const auto zero = by_yaw.find(0);
    row(key.first, key.second, rows, zero == by_yaw.end() ? Rows{} : zero->second);
  }
  row("all", "", all_records(folders), all0);
  return out;
}

}  // namespace hdmnet
