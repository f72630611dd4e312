#include "hdmnet/eval/evaluate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "hdmnet/core/atomic_file.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/io.h"
#include "hdmnet/core/kitti.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/core/transform.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/version.h"

namespace hdmnet {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

// ---------------------------------------------------------------------------------------------------------------
// Pairs

namespace {
int resolved_gap(const DatasetOptions& o) {  // the data library's default, not a second copy of it
  DatasetSpec spec;
  spec.format = parse_dataset_format(o.dataset);
  spec.gap = o.gap;
  return spacing_of(spec);
}
}  // namespace

std::vector<ScanPair> load_eval_pairs(const DatasetOptions& o) {
  if (o.root.empty()) throw Error("the dataset root (--root) is required");
  if (!fs::is_directory(o.root)) throw FileError(o.root, "no such dataset folder (--root)");
  if (!o.pairs_dir.empty() && !fs::is_directory(o.pairs_dir))
    throw FileError(o.pairs_dir, "no such pair-list folder (--pairs-dir)");
  if (o.gap < 0) throw Error("--gap must be positive, got " + std::to_string(o.gap));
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
    spec.sequences = parse_sequence_list(o.sequences);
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
    throw Error("--shard must be I/N with 0 <= I < N (0-based, e.g. 0/4 ... 3/4), got '" + text + "'");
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

namespace {

const char* voxel_mode_name(VoxelMode m) { return m == VoxelMode::kCentroid ? "centroid" : "first"; }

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
  write_file_atomically((fs::path(out_dir) / "summary.json").string(),
                        summary_json(summaries, options, pairs, complete, curves).dump(2) + "\n");
  table = format_table_markdown(summaries, caption_for(options, pairs));
  write_file_atomically((fs::path(out_dir) / "table.md").string(), table);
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
std::string first_difference(const json& a, const json& b, const std::string& prefix = "") {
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

SuccessCriteria criteria_of(const json& o) {
  SuccessCriteria c;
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

const char* kOutputs[] = {"pairs.csv",      "summary.json",   "table.md",         "options.json",
                          "recall_rte.png", "recall_rre.png", "recall_curves.png"};

bool same_preprocessing(const PreprocessOptions& a, const PreprocessOptions& b) {
  return a.voxel_size_m == b.voxel_size_m && a.voxel_mode == b.voxel_mode && a.num_points == b.num_points;
}

std::string status_line(const std::vector<std::string>& methods, const std::map<std::string, std::size_t>& done,
                        const std::map<std::string, std::size_t>& ok) {
  // Compact, so that the bar fits a terminal line with five methods: "recall% icp_p2p 14 icp_p2pl 33 ...".
  std::string s = "recall%";
  for (const auto& m : methods) {
    const std::size_t n = done.count(m) ? done.at(m) : 0;
    char buf[96];
    if (n)
      std::snprintf(buf, sizeof buf, " %s %.0f", m.c_str(),
                    100.0 * static_cast<double>(ok.at(m)) / static_cast<double>(n));
    else
      std::snprintf(buf, sizeof buf, " %s -", m.c_str());
    s += buf;
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Running

EvalReport run_evaluation(const EvalOptions& o, const MethodRegistry& registry) {
  if (o.methods.empty()) throw Error("no methods given (--methods)");
  if (o.out_dir.empty()) throw Error("no output folder given (--out)");
  if (o.threads < 1) throw Error("--threads must be >= 1, got " + std::to_string(o.threads));
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw Error("invalid shard " + std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count));
  {
    std::set<std::string> seen;
    for (const auto& m : o.methods)
      if (!seen.insert(m).second) throw Error("method '" + m + "' is listed twice in --methods");
  }
  // Method options must name a selected method: "ransac.max_iterations=..." without ransac is a mistake.
  std::map<std::string, std::map<std::string, std::string>> settings;
  for (const auto& [key, value] : o.method_options) {
    const auto dot = key.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == key.size())
      throw Error("method option '" + key + "' must be METHOD.KEY=VALUE (e.g. ransac.max_iterations=50000)");
    const std::string method = key.substr(0, dot);
    if (std::find(o.methods.begin(), o.methods.end(), method) == o.methods.end())
      throw Error("method option '" + key + "' is for '" + method + "', which is not among --methods");
    settings[method][key.substr(dot + 1)] = value;
  }

  // Build the methods first: an unknown method or option fails before any work.
  std::vector<std::unique_ptr<RegistrationMethod>> methods;
  json method_options = json::object(), method_labels = json::object();
  for (const auto& name : o.methods) {
    MethodConfig config;
    config.preprocess = o.preprocess;
    config.num_threads = o.threads;
    config.seed = o.seed;
    config.settings = settings[name];
    methods.push_back(registry.create(name, config));
    if (methods.back()->name() != name)
      throw Error("method '" + name + "' reports its name as '" + methods.back()->name() + "'");
    method_options[name] = config.resolved();
    const std::string variant = methods.back()->variant();  // a network's ablation or HRegNet mode, named
    method_labels[name] = registry.label(name) + (variant.empty() ? "" : " (" + variant + ")");
  }

  std::vector<ScanPair> all_pairs = load_eval_pairs(o.data);
  const std::size_t num_total = all_pairs.size();
  if (o.limit > 0 && all_pairs.size() > o.limit) all_pairs.resize(o.limit);
  std::vector<ScanPair> pairs;
  for (std::size_t k = 0; k < all_pairs.size(); ++k)
    if (static_cast<int>(k % static_cast<std::size_t>(o.shard_count)) == o.shard_index) pairs.push_back(all_pairs[k]);
  if (pairs.empty())
    throw Error("shard " + std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count) + " has no pairs (" +
                std::to_string(all_pairs.size()) + " pairs in all)");

  // The resolved options: saved beside the results, and the test of whether an existing OUTDIR can be resumed.
  json options;
  options["command"] = "eval";
  options["hdmnet_version"] = HDMNET_VERSION;
  options["dataset"] = {
      {"dataset", o.data.dataset},
      {"root", fs::absolute(o.data.root).lexically_normal().string()},
      {"pairs_dir",
       o.data.pairs_dir.empty() ? std::string() : fs::absolute(o.data.pairs_dir).lexically_normal().string()},
      {"sequences", o.data.dataset == "kitti" ? o.data.sequences : std::string()},
      {"gap", o.data.pairs_dir.empty() ? resolved_gap(o.data) : 0},
      {"split", o.data.dataset == "nuscenes" && !o.data.pairs_dir.empty() ? o.data.split : std::string()},
      {"nuscenes_version",
       o.data.dataset == "nuscenes" && o.data.pairs_dir.empty() ? o.data.nuscenes_version : std::string()}};
  // Only when given: the outputs of runs from before the option resume as they were.
  if (o.data.min_gap > 0 && o.data.pairs_dir.empty()) options["dataset"]["min_gap"] = o.data.min_gap;
  options["num_pairs_total"] = num_total;
  options["limit"] = o.limit;
  options["shard"] = {{"index", o.shard_index}, {"count", o.shard_count}};
  options["num_pairs_shard"] = pairs.size();
  options["methods"] = o.methods;
  options["method_labels"] = method_labels;
  options["method_options"] = method_options;
  options["preprocess"] = {{"voxel_size_m", o.preprocess.voxel_size_m},
                           {"voxel_mode", voxel_mode_name(o.preprocess.voxel_mode)},
                           {"num_points", o.preprocess.num_points}};
  options["seed"] = o.seed;
  options["drop_non_finite"] = o.drop_non_finite;
  if (o.source_yaw_deg != 0) options["source_yaw_deg"] = o.source_yaw_deg;  // absent when 0: older runs resume
  options["success_criteria"] = {{"max_rte_m", o.criteria.max_rte_m}, {"max_rre_deg", o.criteria.max_rre_deg}};
  options["recall_curves"] = {
      {"max_rte_m", o.curves.max_rte_m}, {"max_rre_deg", o.curves.max_rre_deg}, {"steps", o.curves.steps}};
  options["threads"] = o.threads;
  options["title"] = o.title;
  options["out_dir"] = fs::absolute(o.out_dir).lexically_normal().string();

  fs::create_directories(o.out_dir);
  const fs::path out(o.out_dir);
  const std::string options_path = (out / "options.json").string();
  if (o.overwrite) {
    for (const char* f : kOutputs) fs::remove(out / f);
  } else if (fs::exists(options_path)) {
    // Resuming: everything that changes a record must match; methods may be added (their records are computed).
    const json old = read_json(options_path);
    const auto keys = {"methods", "method_labels", "method_options", "threads", "title", "out_dir", "hdmnet_version"};
    std::string diff = first_difference(without(old, keys), without(options, keys));
    for (const auto& m : o.methods)
      if (diff.empty() && old.contains("method_options") && old["method_options"].contains(m))
        diff = first_difference(old["method_options"][m], options["method_options"][m], "method_options." + m + ".");
    if (!diff.empty())
      throw Error(o.out_dir + " holds a run with other options (" + diff +
                  "): use another --out, or --overwrite to start afresh");
  } else if (fs::exists(out / "pairs.csv")) {
    throw Error(o.out_dir + " has a pairs.csv but no options.json: use another --out, or --overwrite");
  }
  write_file_atomically(options_path, options.dump(2) + "\n");

  PairsCsvAppender csv((out / "pairs.csv").string());
  std::set<std::string> job_ids;
  for (const auto& p : pairs) job_ids.insert(p.id);
  std::set<std::pair<std::string, std::string>> done;
  std::vector<PairRecord> records;
  std::map<std::string, std::size_t> n_done, n_ok;
  for (const auto& r : csv.existing()) {
    if (!job_ids.count(r.id) || std::find(o.methods.begin(), o.methods.end(), r.method) == o.methods.end()) continue;
    if (!done.insert({r.id, r.method}).second) continue;  // a duplicate row (two runs resumed at once): keep the first
    records.push_back(r);
    n_done[r.method]++;
    n_ok[r.method] += to_pair_error(r).success && r.valid ? 1 : 0;
  }
  EvalReport report;
  report.pairs = pairs.size();
  report.rows_resumed = records.size();

  ReadOptions ro;
  ro.non_finite = o.drop_non_finite ? NonFinitePolicy::kDrop : NonFinitePolicy::kError;
  // The bar counts the pairs with work left, so that a resumed run's rate and ETA are not flattered by skipped pairs.
  std::size_t pairs_todo = 0;
  for (const ScanPair& p : pairs)
    for (const auto& m : o.methods)
      if (!done.count({p.id, m})) {
        ++pairs_todo;
        break;
      }
  std::unique_ptr<ProgressBar> bar;
  if (o.progress && pairs_todo > 0) bar = std::make_unique<ProgressBar>("eval", pairs_todo);
  std::size_t pairs_done = 0;

  auto record_failure = [&](const ScanPair& p, std::size_t m, const std::string& why, double e2e_ms) {
    PairRecord r;
    r.id = p.id;
    r.method = o.methods[m];
    r.error = why;
    r.time_end_to_end_ms = e2e_ms;
    csv.append(r);
    records.push_back(r);
    n_done[r.method]++;
    n_ok[r.method] += 0;
    ++report.rows_run;
  };

  for (const ScanPair& p : pairs) {
    std::vector<std::size_t> needed;
    for (std::size_t m = 0; m < methods.size(); ++m)
      if (!done.count({p.id, o.methods[m]})) needed.push_back(m);
    if (needed.empty()) continue;
    {
      const auto t_read = std::chrono::steady_clock::now();
      PointCloud source_raw, target_raw;
      std::string read_error;
      try {
        source_raw = read_point_cloud(p.source_path, ro);
        target_raw = read_point_cloud(p.target_path, ro);
      } catch (const std::exception& e) {
        read_error = std::string("reading the scans: ") + e.what();
      }
      const double read_ms = ms_since(t_read);
      // --source-yaw-deg: the source turned about its sensor's vertical axis, so the ground truth becomes
      // T_target_source * Rz(yaw)^-1 (a test of how far the methods depend on the relative yaw).
      Transform T_gt = p.T_target_source;
      if (o.source_yaw_deg != 0 && read_error.empty()) {
        Transform Rz = Transform::Identity();
        Rz.linear() = rotation_from_ypr(o.source_yaw_deg * M_PI / 180.0, 0, 0);
        source_raw = transformed(source_raw, Rz);
        T_gt = p.T_target_source * Rz.inverse();
      }
      if (!read_error.empty()) {
        for (std::size_t m : needed) record_failure(p, m, read_error, std::numeric_limits<double>::quiet_NaN());
      } else {
        // Methods sharing a preprocessing share its result; each is charged its full time (read included).
        struct Prepared {
          PreprocessOptions options;
          PointCloud source, target;
          double ms = 0;
          std::string error;
        };
        std::vector<Prepared> prepared;
        const uint64_t seed = eval_pair_seed(p.id, o.seed);
        for (std::size_t m : needed) {
          const PreprocessOptions po = methods[m]->preprocessing();
          auto it = std::find_if(prepared.begin(), prepared.end(),
                                 [&](const Prepared& x) { return same_preprocessing(x.options, po); });
          if (it == prepared.end()) {
            Prepared x;
            x.options = po;
            const auto t0 = std::chrono::steady_clock::now();
            try {
              PreprocessOptions s = po;
              s.seed = seed;  // the pair's own seeds, so that its samples do not depend on the order of pairs
              PreparedPair prepared_pair = prepare_pair(source_raw, target_raw, s);
              x.source = std::move(prepared_pair.source);
              x.target = std::move(prepared_pair.target);
            } catch (const std::exception& e) {
              x.error = std::string("preprocessing (voxel ") + std::to_string(po.voxel_size_m) + " m): " + e.what();
            }
            x.ms = ms_since(t0);
            prepared.push_back(std::move(x));
            it = prepared.end() - 1;
          }
          if (!it->error.empty()) {
            record_failure(p, m, it->error, std::numeric_limits<double>::quiet_NaN());
            continue;
          }
          PairRecord r;
          r.id = p.id;
          r.method = o.methods[m];
          const auto t0 = std::chrono::steady_clock::now();
          try {
            const RegistrationResult res = methods[m]->register_pair(it->source, it->target);
            r.time_method_ms = ms_since(t0);
            r.valid = res.valid;
            r.confidence = res.confidence;
            r.inliers = res.inliers;
            r.overlap = res.verification.overlap;
            r.constraint = res.verification.constraint;
            r.slip_ratio = res.verification.slip_ratio;
            r.turn_ratio = res.verification.turn_ratio;
            if (res.valid || res.declined) {
              // A declined estimate keeps its errors, so that the validity flag itself can be scored; it counts
              // as a failure all the same (to_pair_error).
              const PairError e = evaluate_pair(res.T_target_source, T_gt, o.criteria);
              r.rte_m = e.rte_m;
              r.rre_deg = e.rre_deg;
              r.success = res.valid && e.success;
              r.has_estimate = true;
              r.T_target_source = res.T_target_source;
              if (!res.valid) r.error = res.message;
              if (res.valid) r.note = res.message;
            } else {
              r.error = res.message.empty() ? "the method returned no estimate" : res.message;
            }
          } catch (const std::exception& e) {
            r.time_method_ms = ms_since(t0);
            r.valid = false;
            r.error = e.what();
          }
          r.time_end_to_end_ms = read_ms + it->ms + r.time_method_ms;
          csv.append(r);
          records.push_back(r);
          n_done[r.method]++;
          n_ok[r.method] += r.success ? 1 : 0;
          ++report.rows_run;
        }
      }
    }
    ++pairs_done;
    if (bar) bar->update(pairs_done, status_line(o.methods, n_done, n_ok));
  }
  if (bar) bar->finish(status_line(o.methods, n_done, n_ok));

  report.complete = records.size() == pairs.size() * methods.size();
  report.summaries = summarize_records(records, o.methods, labels_of(options, o.methods), o.criteria, o.curves);
  write_reports(o.out_dir, report.summaries, options, pairs.size(), report.complete, o.curves, o.plots,
                report.table_markdown);
  return report;
}

// ---------------------------------------------------------------------------------------------------------------
// Merging

EvalReport merge_evaluations(const std::vector<std::string>& shard_dirs, const std::string& out_dir,
                             bool allow_partial) {
  if (shard_dirs.empty()) throw Error("eval-merge: no shard folders given");
  if (out_dir.empty()) throw Error("eval-merge: no output folder given (--out)");
  const auto identity_keys = {"shard", "num_pairs_shard", "threads", "title", "out_dir", "hdmnet_version", "dataset"};
  json first;
  std::vector<std::string> methods;
  std::set<int> indices;
  int count = 0;
  std::vector<PairRecord> records;
  std::set<std::pair<std::string, std::string>> seen;
  std::size_t pairs = 0;
  for (const auto& dir : shard_dirs) {
    const std::string options_path = (fs::path(dir) / "options.json").string();
    const json o = read_json(options_path);
    if (o.value("command", "") != "eval") throw FileError(options_path, "not the options of an `hdmnet eval` run");
    const int index = o.at("shard").at("index").get<int>(), n = o.at("shard").at("count").get<int>();
    if (first.is_null()) {
      first = o;
      methods = o.at("methods").get<std::vector<std::string>>();
      count = n;
    } else {
      // Shards may run on machines with other mount points: the dataset must agree except for its paths.
      const std::string d1 = first_difference(without(first, identity_keys), without(o, identity_keys));
      const auto paths = {"root", "pairs_dir"};
      const std::string d2 = first_difference(without(first.at("dataset"), paths), without(o.at("dataset"), paths));
      if (!d1.empty() || !d2.empty())
        throw Error("eval-merge: " + dir + " ran with other options than " + shard_dirs.front() + " (" +
                    (d1.empty() ? "dataset." + d2 : d1) + ")");
      if (n != count)
        throw Error("eval-merge: " + dir + " is shard " + std::to_string(index) + "/" + std::to_string(n) + " but " +
                    shard_dirs.front() + " is of " + std::to_string(count) + " shards");
    }
    if (!indices.insert(index).second)
      throw Error("eval-merge: shard " + std::to_string(index) + "/" + std::to_string(n) + " is given twice (" + dir +
                  ")");
    const std::size_t expected = o.at("num_pairs_shard").get<std::size_t>();
    const auto content = read_pairs_csv((fs::path(dir) / "pairs.csv").string());
    std::size_t kept = 0;
    for (const auto& r : content.records) {
      if (std::find(methods.begin(), methods.end(), r.method) == methods.end()) continue;
      if (!seen.insert({r.id, r.method}).second) continue;  // duplicate row of a resumed run, or overlapping shards
      records.push_back(r);
      ++kept;
    }
    if (kept != expected * methods.size() && !allow_partial)
      throw Error("eval-merge: shard " + std::to_string(index) + "/" + std::to_string(n) + " in " + dir +
                  " is incomplete (" + std::to_string(kept) + " of " + std::to_string(expected * methods.size()) +
                  " records): resume it with the same command, or pass --allow-partial");
    pairs += expected;
  }
  if (static_cast<int>(indices.size()) != count && !allow_partial) {
    std::string missing;
    for (int i = 0; i < count; ++i)
      if (!indices.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
    throw Error("eval-merge: shards missing: " + missing + " of " + std::to_string(count) +
                " (pass --allow-partial to merge what is there)");
  }

  fs::create_directories(out_dir);
  json merged = first;
  merged["shard"] = {{"index", 0}, {"count", 1}};
  merged["num_pairs_shard"] = pairs;
  merged["out_dir"] = fs::absolute(out_dir).lexically_normal().string();
  merged["merged_from"] = shard_dirs;
  write_file_atomically((fs::path(out_dir) / "options.json").string(), merged.dump(2) + "\n");

  // pairs.csv of the merge: every record, ordered by pair id then method, written at once.
  std::vector<const PairRecord*> sorted;
  for (const auto& r : records) sorted.push_back(&r);
  std::stable_sort(sorted.begin(), sorted.end(), [&](const PairRecord* a, const PairRecord* b) {
    if (a->id != b->id) return a->id < b->id;
    return std::find(methods.begin(), methods.end(), a->method) < std::find(methods.begin(), methods.end(), b->method);
  });
  std::string csv = pairs_csv_header();
  for (const PairRecord* r : sorted) csv += format_pairs_csv_row(*r);
  write_file_atomically((fs::path(out_dir) / "pairs.csv").string(), csv);

  EvalReport report;
  report.pairs = pairs;
  report.rows_resumed = records.size();
  report.complete = records.size() == pairs * methods.size() && static_cast<int>(indices.size()) == count;
  const RecallCurveOptions curves = curves_of(first);
  report.summaries = summarize_records(records, methods, labels_of(first, methods), criteria_of(first), curves);
  write_reports(out_dir, report.summaries, merged, pairs, report.complete, curves, RecallPlotOptions{},
                report.table_markdown);
  return report;
}

EvalReport compare_evaluations(const std::vector<ComparedRun>& runs, const std::string& method,
                               const std::string& out_dir, const std::string& title) {
  if (runs.size() < 2) throw Error("eval-compare: give at least two run folders");
  if (out_dir.empty()) throw Error("eval-compare: no output folder given (--out)");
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
  write_file_atomically((fs::path(out_dir) / "options.json").string(), options.dump(2) + "\n");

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
