// The evaluation harness's pairs, reports, shard merging and run comparison (include/hdmnet/eval/evaluate.h); the
// run itself is run_evaluation.cpp.
#include "hdmnet/eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "eval_internal.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/version.h"

namespace hdmnet {

namespace fs = std::filesystem;
using eval_detail::json;

// ---------------------------------------------------------------------------------------------------------------
// Pairs

namespace eval_detail {
int resolved_gap(const DatasetOptions& o) {  // the data library's default, not a second copy of it
  DatasetSpec spec;
  spec.format = parse_dataset_format(o.dataset);
  spec.gap = o.gap;
  return spacing_of(spec);
}
}  // namespace eval_detail
using namespace eval_detail;  // the helpers the run shares (eval_internal.h)

std::vector<ScanPair> load_eval_pairs(const DatasetOptions& o) {
  if (o.root.empty()) throw Error("the dataset root (`root`) is required");
  if (!fs::is_directory(o.root)) throw FileError(o.root, "no such dataset folder (`root`)");
  if (!o.pairs_dir.empty() && !fs::is_directory(o.pairs_dir))
    throw FileError(o.pairs_dir, "no such pair-list folder (`pairs_dir`)");
  if (o.gap < 0) throw Error("`gap` must be positive, got " + std::to_string(o.gap));
  // The data library's readers (include/hdmnet/data/dataset.h) do the work; this names the source in messages.
  DatasetSpec spec;
  spec.format = parse_dataset_format(o.dataset);
  spec.root = o.root;
  spec.gap = resolved_gap(o);
  spec.min_gap = o.min_gap;
  spec.nuscenes_version = o.nuscenes_version;
  const std::string spacings =
      (o.min_gap > 0 ? std::to_string(o.min_gap) + "-" : std::string()) + std::to_string(spec.gap);
  std::string where;
  if (spec.format == DatasetFormat::kKitti) {
    spec.sequences = io::parse_sequence_list(o.sequences);
    spec.pair_lists = o.pairs_dir;
    where = o.pairs_dir.empty() ? o.root + " (poses, gap " + spacings + ", sequences " + o.sequences + ")"
                                : o.pairs_dir + " (sequences " + o.sequences + ")";
  } else {
    if (!o.pairs_dir.empty()) spec.pair_lists = (fs::path(o.pairs_dir) / (o.split + ".txt")).string();
    where = o.pairs_dir.empty() ? o.root + "/" + o.nuscenes_version + " (key frames, gap " + spacings + ")"
                                : spec.pair_lists;
  }
  std::vector<ScanPair> pairs = load_scan_pairs(spec);
  if (pairs.empty()) throw Error("no pairs found in " + where);
  std::set<std::string> ids;
  for (const auto& p : pairs)
    if (!ids.insert(p.id).second) throw Error("pair id '" + p.id + "' occurs twice in " + where);
  return pairs;
}

std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&] {
    throw Error("`shard` must be I/N with 0 <= I < N (0-based, e.g. 0/4 ... 3/4), got '" + text + "'");
  };
  if (slash == std::string::npos) bad();
  try {
    std::size_t a = 0, b = 0;
    const int i = std::stoi(text.substr(0, slash), &a);
    const int n = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1 || n < 1 || i < 0 || i >= n) bad();
    return {i, n};
  } catch (const std::logic_error&) {
    bad();
  }
  return {0, 1};
}

uint64_t eval_pair_seed(const std::string& id, uint64_t seed) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : id) h = (h ^ c) * 1099511628211ull;
  return h ^ (seed * 0x9e3779b97f4a7c15ull);
}

// ---------------------------------------------------------------------------------------------------------------
// Reports

namespace eval_detail {

const char* voxel_mode_name(geometry::VoxelMode m) {
  return m == geometry::VoxelMode::kCentroid ? "centroid" : "first";
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json summary_json(const std::vector<MethodSummary>& summaries, const json& options, std::size_t pairs, bool complete,
                  const RecallCurveOptions& curves) {
  json j;
  j["hdmnet_version"] = HDMNET_VERSION;
  j["dataset"] = options.at("dataset");
  j["pairs"] = pairs;
  j["complete"] = complete;
  j["shard"] = options.at("shard");
  j["success_criteria"] = options.at("success_criteria");
  json methods = json::object();
  for (const auto& s : summaries) {
    json m;
    m["label"] = s.label;
    m["pairs"] = s.errors.pairs;
    m["successes"] = s.errors.successes;
    m["recall"] = s.errors.recall;
    m["rte_mean_m"] = number_or_null(s.errors.rte_mean_m);
    m["rte_std_m"] = number_or_null(s.errors.rte_std_m);
    m["rre_mean_deg"] = number_or_null(s.errors.rre_mean_deg);
    m["rre_std_deg"] = number_or_null(s.errors.rre_std_deg);
    m["valid"] = s.valid;
    m["failed"] = s.failed;
    json by_sequence = json::object();
    for (const auto& g : s.by_sequence)
      by_sequence[g.sequence] = {{"pairs", g.pairs},
                                 {"successes", g.successes},
                                 {"recall", static_cast<double>(g.successes) / static_cast<double>(g.pairs)}};
    m["by_sequence"] = by_sequence;
    m["validity_flag"] = {{"estimates", s.flag.estimates},
                          {"failures", s.flag.failures},
                          {"declined", s.flag.declined},
                          {"declined_failures", s.flag.declined_failures},
                          {"precision", number_or_null(s.flag.precision())},
                          {"recall", number_or_null(s.flag.recall())}};
    m["time_ms_mean"] = number_or_null(s.end_to_end.mean_ms);  // end to end: read + voxelise + sample + method
    m["time_ms_median"] = number_or_null(s.end_to_end.median_ms);
    m["method_time_ms_mean"] = number_or_null(s.method_only.mean_ms);
    m["method_time_ms_median"] = number_or_null(s.method_only.median_ms);
    m["recall_curve_rte"] = {{"thresholds_m", curves.rte_thresholds_m()}, {"recall", s.recall_rte}};
    m["recall_curve_rre"] = {{"thresholds_deg", curves.rre_thresholds_deg()}, {"recall", s.recall_rre}};
    methods[s.method] = std::move(m);
  }
  j["methods"] = std::move(methods);
  return j;
}

// "KITTI 08-10", "nuScenes test", or the run's --title.
std::string data_title(const json& options) {
  if (options.contains("title") && !options.at("title").get<std::string>().empty())
    return options.at("title").get<std::string>();
  const json& d = options.at("dataset");
  return d.at("dataset").get<std::string>() == "kitti" ? "KITTI " + d.at("sequences").get<std::string>()
                                                       : "nuScenes " + d.at("split").get<std::string>();
}

std::string caption_for(const json& options, std::size_t pairs) {
  const std::string what = data_title(options);
  char crit[96];
  std::snprintf(crit, sizeof crit, "success: RTE < %g m and RRE < %g°",
                options.at("success_criteria").at("max_rte_m").get<double>(),
                options.at("success_criteria").at("max_rre_deg").get<double>());
  return what + ", " + std::to_string(pairs) + " pairs (" + crit + "; RTE / RRE over successful pairs; times per pair)";
}

std::string title_for(const json& options, std::size_t pairs) {
  return data_title(options) + ", " + std::to_string(pairs) + " pairs";
}

void write_reports(const std::string& out_dir, const std::vector<MethodSummary>& summaries, const json& options,
                   std::size_t pairs, bool complete, const RecallCurveOptions& curves, const RecallPlotOptions& plots,
                   std::string& table) {
  io::write_file_atomically((fs::path(out_dir) / "summary.json").string(),
                            summary_json(summaries, options, pairs, complete, curves).dump(2) + "\n");
  table = format_table_markdown(summaries, caption_for(options, pairs));
  io::write_file_atomically((fs::path(out_dir) / "table.md").string(), table);
  write_recall_plots(out_dir, summaries, curves, title_for(options, pairs), plots);
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, "no such file (not an hdmnet eval output folder?)");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw FileError(path, std::string("not valid JSON: ") + e.what());
  }
}

json without(json j, std::initializer_list<const char*> keys) {
  for (const char* k : keys) j.erase(k);
  return j;
}

// The first key where two option objects differ, for an error message.
std::string first_difference(const json& a, const json& b, const std::string& prefix) {
  if (a.is_object() && b.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) return prefix + it.key() + " (only in one)";
      const std::string d = first_difference(it.value(), b.at(it.key()), prefix + it.key() + ".");
      if (!d.empty()) return d;
    }
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!a.contains(it.key())) return prefix + it.key() + " (only in one)";
    return "";
  }
  if (a != b) return prefix.substr(0, prefix.size() - 1) + " (" + a.dump() + " vs " + b.dump() + ")";
  return "";
}

std::vector<std::string> labels_of(const json& options, const std::vector<std::string>& methods) {
  std::vector<std::string> labels;
  for (const auto& m : methods)
    labels.push_back(options.at("method_labels").contains(m) ? options.at("method_labels").at(m).get<std::string>()
                                                             : m);
  return labels;
}

geometry::SuccessCriteria criteria_of(const json& o) {
  geometry::SuccessCriteria c;
  c.max_rte_m = o.at("success_criteria").at("max_rte_m").get<double>();
  c.max_rre_deg = o.at("success_criteria").at("max_rre_deg").get<double>();
  return c;
}

RecallCurveOptions curves_of(const json& o) {
  RecallCurveOptions c;
  c.max_rte_m = o.at("recall_curves").at("max_rte_m").get<double>();
  c.max_rre_deg = o.at("recall_curves").at("max_rre_deg").get<double>();
  c.steps = o.at("recall_curves").at("steps").get<int>();
  return c;
}

const char* const kOutputs[] = {"pairs.csv",      "summary.json",   "table.md",         "options.json",
                                "recall_rte.png", "recall_rre.png", "recall_curves.png"};

}  // namespace eval_detail

// ---------------------------------------------------------------------------------------------------------------
// Merging

namespace {

// The shards' records, checked against each other: the same options (paths aside), each shard once, and each
// complete unless `allow_partial`.
struct Shards {
  json first;  ///< the first shard's options
  std::vector<std::string> methods;
  int count = 0;  ///< shards the run was cut into
  std::set<int> indices;
  std::vector<PairRecord> records;
  std::size_t pairs = 0;
};

void check_shard_agrees(const Shards& s, const json& o, const std::string& dir, const std::string& first_dir) {
  const auto identity_keys = {"shard", "num_pairs_shard", "threads", "title", "out_dir", "hdmnet_version", "dataset"};
  // Shards may run on machines with other mount points: the dataset must agree except for its paths.
  const std::string d1 = first_difference(without(s.first, identity_keys), without(o, identity_keys));
  const auto paths = {"root", "pairs_dir"};
  const std::string d2 = first_difference(without(s.first.at("dataset"), paths), without(o.at("dataset"), paths));
  if (!d1.empty() || !d2.empty())
    throw Error("eval-merge: " + dir + " ran with other options than " + first_dir + " (" +
                (d1.empty() ? "dataset." + d2 : d1) + ")");
  const int index = o.at("shard").at("index").get<int>(), n = o.at("shard").at("count").get<int>();
  if (n != s.count)
    throw Error("eval-merge: " + dir + " is shard " + std::to_string(index) + "/" + std::to_string(n) + " but " +
                first_dir + " is of " + std::to_string(s.count) + " shards");
}

Shards read_shards(const std::vector<std::string>& shard_dirs, bool allow_partial) {
  Shards s;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& dir : shard_dirs) {
    const std::string options_path = (fs::path(dir) / "options.json").string();
    const json o = read_json(options_path);
    if (o.value("command", "") != "eval") throw FileError(options_path, "not the options of an `hdmnet eval` run");
    const int index = o.at("shard").at("index").get<int>(), n = o.at("shard").at("count").get<int>();
    if (s.first.is_null()) {
      s.first = o;
      s.methods = o.at("methods").get<std::vector<std::string>>();
      s.count = n;
    } else {
      check_shard_agrees(s, o, dir, shard_dirs.front());
    }
    if (!s.indices.insert(index).second)
      throw Error("eval-merge: shard " + std::to_string(index) + "/" + std::to_string(n) + " is given twice (" + dir +
                  ")");
    const std::size_t expected = o.at("num_pairs_shard").get<std::size_t>();
    const auto content = read_pairs_csv((fs::path(dir) / "pairs.csv").string());
    std::size_t kept = 0;
    for (const auto& r : content.records) {
      if (std::find(s.methods.begin(), s.methods.end(), r.method) == s.methods.end()) continue;
      if (!seen.insert({r.id, r.method}).second) continue;  // duplicate row of a resumed run, or overlapping shards
      s.records.push_back(r);
      ++kept;
    }
    if (kept != expected * s.methods.size() && !allow_partial)
      throw Error("eval-merge: shard " + std::to_string(index) + "/" + std::to_string(n) + " in " + dir +
                  " is incomplete (" + std::to_string(kept) + " of " + std::to_string(expected * s.methods.size()) +
                  " records): resume it with the same command, or pass `allow_partial`");
    s.pairs += expected;
  }
  if (static_cast<int>(s.indices.size()) != s.count && !allow_partial) {
    std::string missing;
    for (int i = 0; i < s.count; ++i)
      if (!s.indices.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
    throw Error("eval-merge: shards missing: " + missing + " of " + std::to_string(s.count) +
                " (pass `allow_partial` to merge what is there)");
  }
  return s;
}

}  // namespace

EvalReport merge_evaluations(const std::vector<std::string>& shard_dirs, const std::string& out_dir,
                             bool allow_partial) {
  if (shard_dirs.empty()) throw Error("eval-merge: no shard folders given");
  if (out_dir.empty()) throw Error("eval-merge: no output folder given (`out_dir`)");
  const Shards shards = read_shards(shard_dirs, allow_partial);
  const json& first = shards.first;
  const std::vector<std::string>& methods = shards.methods;
  const std::vector<PairRecord>& records = shards.records;
  const std::size_t pairs = shards.pairs;
  fs::create_directories(out_dir);
  json merged = first;
  merged["shard"] = {{"index", 0}, {"count", 1}};
  merged["num_pairs_shard"] = pairs;
  merged["out_dir"] = fs::absolute(out_dir).lexically_normal().string();
  merged["merged_from"] = shard_dirs;
  io::write_file_atomically((fs::path(out_dir) / "options.json").string(), merged.dump(2) + "\n");

  // pairs.csv of the merge: every record, ordered by pair id then method, written at once.
  std::vector<const PairRecord*> sorted;
  for (const auto& r : records) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(), [&](const PairRecord* a, const PairRecord* b) {
    if (a->id != b->id) return a->id < b->id;
    return std::find(methods.begin(), methods.end(), a->method) < std::find(methods.begin(), methods.end(), b->method);
  });
  std::string csv = pairs_csv_header();
  for (const PairRecord* r : sorted) csv += format_pairs_csv_row(*r);
  io::write_file_atomically((fs::path(out_dir) / "pairs.csv").string(), csv);

  EvalReport report;
  report.pairs = pairs;
  report.rows_resumed = records.size();
  report.complete = records.size() == pairs * methods.size() && static_cast<int>(shards.indices.size()) == shards.count;
  const RecallCurveOptions curves = curves_of(first);
  report.summaries = summarize_records(records, methods, labels_of(first, methods), criteria_of(first), curves);
  write_reports(out_dir, report.summaries, merged, pairs, report.complete, curves, RecallPlotOptions{},
                report.table_markdown);
  return report;
}

EvalReport compare_evaluations(const std::vector<ComparedRun>& runs, const std::string& method,
                               const std::string& out_dir, const std::string& title) {
  if (runs.size() < 2) throw Error("eval-compare: give at least two run folders");
  if (out_dir.empty()) throw Error("eval-compare: no output folder given (`out_dir`)");
  // Runs compare only over the same pairs, judged by the same criteria: everything but the methods, their options
  // and the bookkeeping must agree.
  const auto bookkeeping = {"methods", "method_labels", "method_options", "threads",
                            "title",   "out_dir",       "hdmnet_version"};
  json first;
  std::set<std::string> first_ids;
  std::vector<PairRecord> records;
  std::vector<std::string> methods, labels;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string& dir = runs[i].dir;
    const std::string options_path = (fs::path(dir) / "options.json").string();
    const json o = read_json(options_path);
    if (o.value("command", "") != "eval") throw FileError(options_path, "not the options of an `hdmnet eval` run");
    const auto run_methods = o.at("methods").get<std::vector<std::string>>();
    if (std::find(run_methods.begin(), run_methods.end(), method) == run_methods.end())
      throw FileError(options_path, "the run has no method '" + method + "'");
    if (first.is_null()) {
      first = o;
    } else {
      const std::string d = first_difference(without(first, bookkeeping), without(o, bookkeeping));
      if (!d.empty())
        throw Error("eval-compare: " + dir + " ran on other pairs or criteria than " + runs.front().dir + " (" + d +
                    ")");
    }
    std::set<std::string> ids;
    const std::string name = "run" + std::to_string(i);  // distinct names: the runs may share the method's name
    for (const auto& r : read_pairs_csv((fs::path(dir) / "pairs.csv").string()).records) {
      if (r.method != method || !ids.insert(r.id).second) continue;  // a duplicate row of a resumed run
      records.push_back(r);
      records.back().method = name;
    }
    const std::size_t expected = o.at("num_pairs_shard").get<std::size_t>();
    if (ids.size() != expected)
      throw Error("eval-compare: " + dir + " has " + std::to_string(ids.size()) + " of its " +
                  std::to_string(expected) + " " + method + " records: finish it with the same `hdmnet eval` command");
    if (i == 0) first_ids = ids;
    methods.push_back(name);
    labels.push_back(runs[i].label.empty() ? fs::path(dir).lexically_normal().filename().string() : runs[i].label);
  }

  fs::create_directories(out_dir);
  json options = first;
  options["methods"] = methods;
  options["method_labels"] = json::object();
  for (std::size_t i = 0; i < methods.size(); ++i) options["method_labels"][methods[i]] = labels[i];
  options.erase("method_options");
  options["compared_method"] = method;
  json from = json::array();
  for (const auto& r : runs) from.push_back(fs::absolute(r.dir).lexically_normal().string());
  options["compared_from"] = from;
  if (!title.empty()) options["title"] = title;
  options["out_dir"] = fs::absolute(out_dir).lexically_normal().string();
  io::write_file_atomically((fs::path(out_dir) / "options.json").string(), options.dump(2) + "\n");

  EvalReport report;
  report.pairs = first_ids.size();
  report.rows_resumed = records.size();
  report.complete = true;
  const RecallCurveOptions curves = curves_of(first);
  report.summaries = summarize_records(records, methods, labels, criteria_of(first), curves);
  write_reports(out_dir, report.summaries, options, report.pairs, true, curves, RecallPlotOptions{},
                report.table_markdown);
  return report;
}

}  // namespace hdmnet
