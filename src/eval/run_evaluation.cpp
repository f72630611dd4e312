// hdmnet eval's run (include/hdmnet/eval/evaluate.h) as four steps: the plan (methods built, the shard's pairs, the
// resolved options), the resume (the output folder checked against those options, its records read back), the run
// (each pair read, prepared once per preprocessing and registered by every method with work left), the report.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include "eval_internal.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/io/io.h"
#include "hdmnet/version.h"

namespace hdmnet {

namespace fs = std::filesystem;
using eval_detail::json;

namespace {

void check_options(const EvalOptions& o) {
  if (o.methods.empty()) throw Error("no methods given (`methods`)");
  if (o.out_dir.empty()) throw Error("no output folder given (`out_dir`)");
  if (o.threads < 1) throw Error("`threads` must be >= 1, got " + std::to_string(o.threads));
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw Error("invalid shard " + std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count));
  std::set<std::string> seen;
  for (const auto& m : o.methods)
    if (!seen.insert(m).second) throw Error("method '" + m + "' is listed twice in `methods`");
}

// METHOD.KEY=VALUE by method. A key must name a selected method: "ransac.max_iterations=..." without ransac is a
// mistake.
std::map<std::string, std::map<std::string, std::string>> settings_by_method(const EvalOptions& o) {
  std::map<std::string, std::map<std::string, std::string>> settings;
  for (const auto& [key, value] : o.method_options) {
    const auto dot = key.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == key.size())
      throw Error("method option '" + key + "' must be METHOD.KEY=VALUE (e.g. ransac.max_iterations=50000)");
    const std::string method = key.substr(0, dot);
    if (std::find(o.methods.begin(), o.methods.end(), method) == o.methods.end())
      throw Error("method option '" + key + "' is for '" + method + "', which is not among `methods`");
    settings[method][key.substr(dot + 1)] = value;
  }
  return settings;
}

// What a run does: its methods (built first, so that an unknown method or option fails before any work), the
// shard's pairs, and the resolved options saved beside the results (the test of whether a folder can be resumed).
struct EvalPlan {
  std::vector<std::unique_ptr<RegistrationMethod>> methods;
  std::vector<ScanPair> pairs;
  json options;
};

json resolved_options(const EvalOptions& o, std::size_t num_total, std::size_t num_shard, const json& method_labels,
                      const json& method_options) {
  json options;
  options["command"] = "eval";
  options["hdmnet_version"] = HDMNET_VERSION;
  options["dataset"] = {
      {"dataset", o.data.dataset},
      {"root", fs::absolute(o.data.root).lexically_normal().string()},
      {"pairs_dir",
       o.data.pairs_dir.empty() ? std::string() : fs::absolute(o.data.pairs_dir).lexically_normal().string()},
      {"sequences", o.data.dataset == "kitti" ? o.data.sequences : std::string()},
      {"gap", o.data.pairs_dir.empty() ? eval_detail::resolved_gap(o.data) : 0},
      {"split", o.data.dataset == "nuscenes" && !o.data.pairs_dir.empty() ? o.data.split : std::string()},
      {"nuscenes_version",
       o.data.dataset == "nuscenes" && o.data.pairs_dir.empty() ? o.data.nuscenes_version : std::string()}};
  // Only when given: the outputs of runs from before the option resume as they were.
  if (o.data.min_gap > 0 && o.data.pairs_dir.empty()) options["dataset"]["min_gap"] = o.data.min_gap;
  options["num_pairs_total"] = num_total;
  options["limit"] = o.limit;
  options["shard"] = {{"index", o.shard_index}, {"count", o.shard_count}};
  options["num_pairs_shard"] = num_shard;
  options["methods"] = o.methods;
  options["method_labels"] = method_labels;
  options["method_options"] = method_options;
  options["preprocess"] = {{"voxel_size_m", o.preprocess.voxel_size_m},
                           {"voxel_mode", eval_detail::voxel_mode_name(o.preprocess.voxel_mode)},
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
  return options;
}

EvalPlan plan_evaluation(const EvalOptions& o, const MethodRegistry& registry) {
  check_options(o);
  auto settings = settings_by_method(o);
  EvalPlan plan;
  json method_options = json::object(), method_labels = json::object();
  for (const auto& name : o.methods) {
    MethodConfig config;
    config.preprocess = o.preprocess;
    config.num_threads = o.threads;
    config.seed = o.seed;
    config.settings = settings[name];
    plan.methods.push_back(registry.create(name, config));
    if (plan.methods.back()->name() != name)
      throw Error("method '" + name + "' reports its name as '" + plan.methods.back()->name() + "'");
    method_options[name] = config.resolved();
    const std::string variant = plan.methods.back()->variant();  // a network's ablation or HRegNet mode, named
    method_labels[name] = registry.label(name) + (variant.empty() ? "" : " (" + variant + ")");
  }

  std::vector<ScanPair> all_pairs = load_eval_pairs(o.data);
  const std::size_t num_total = all_pairs.size();
  if (o.limit > 0 && all_pairs.size() > o.limit) all_pairs.resize(o.limit);
  for (std::size_t k = 0; k < all_pairs.size(); ++k)
    if (static_cast<int>(k % static_cast<std::size_t>(o.shard_count)) == o.shard_index)
      plan.pairs.push_back(all_pairs[k]);
  if (plan.pairs.empty())
    throw Error("shard " + std::to_string(o.shard_index) + "/" + std::to_string(o.shard_count) + " has no pairs (" +
                std::to_string(all_pairs.size()) + " pairs in all)");
  plan.options = resolved_options(o, num_total, plan.pairs.size(), method_labels, method_options);
  return plan;
}

// The output folder made ready: emptied with --overwrite, or checked against the options of the run it holds
// (everything that changes a record must match; methods may be added, their records are computed); then the
// options written.
void prepare_out_dir(const EvalOptions& o, const json& options) {
  fs::create_directories(o.out_dir);
  const fs::path out(o.out_dir);
  const std::string options_path = (out / "options.json").string();
  if (o.overwrite) {
    for (const char* f : eval_detail::kOutputs) fs::remove(out / f);
  } else if (fs::exists(options_path)) {
    const json old = eval_detail::read_json(options_path);
    const auto keys = {"methods", "method_labels", "method_options", "threads", "title", "out_dir", "hdmnet_version"};
    std::string diff =
        eval_detail::first_difference(eval_detail::without(old, keys), eval_detail::without(options, keys));
    for (const auto& m : o.methods)
      if (diff.empty() && old.contains("method_options") && old["method_options"].contains(m))
        diff = eval_detail::first_difference(old["method_options"][m], options["method_options"][m],
                                             "method_options." + m + ".");
    if (!diff.empty())
      throw Error(o.out_dir + " holds a run with other options (" + diff +
                  "): use another `out_dir`, or `overwrite` to start afresh");
  } else if (fs::exists(out / "pairs.csv")) {
    throw Error(o.out_dir + " has a pairs.csv but no options.json: use another `out_dir`, or `overwrite`");
  }
  io::write_file_atomically(options_path, options.dump(2) + "\n");
}

// The records so far: read back from pairs.csv on resume, then appended to as pairs run.
struct EvalRecords {
  std::set<std::pair<std::string, std::string>> done;  ///< (pair id, method)
  std::vector<PairRecord> records;
  std::map<std::string, std::size_t> n_done, n_ok;  ///< by method, for the progress bar

  void add(const PairRecord& r) {
    records.push_back(r);
    n_done[r.method]++;
    n_ok[r.method] += r.success ? 1 : 0;
  }
};

EvalRecords resumed_records(const EvalOptions& o, const EvalPlan& plan, const PairsCsvAppender& csv) {
  std::set<std::string> job_ids;
  for (const auto& p : plan.pairs) job_ids.insert(p.id);
  EvalRecords out;
  for (const auto& r : csv.existing()) {
    if (!job_ids.count(r.id) || std::find(o.methods.begin(), o.methods.end(), r.method) == o.methods.end()) continue;
    if (!out.done.insert({r.id, r.method}).second) continue;  // a duplicate row (two runs resumed at once): the first
    out.records.push_back(r);
    out.n_done[r.method]++;
    out.n_ok[r.method] += to_pair_error(r).success && r.valid ? 1 : 0;
  }
  return out;
}

bool same_preprocessing(const geometry::PreprocessOptions& a, const geometry::PreprocessOptions& b) {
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

// One pair's raw scans, read and (with --source-yaw-deg) the source turned about its sensor's vertical axis, with
// the ground truth that goes with them: T_target_source * Rz(yaw)^-1 (a test of how far the methods depend on the
// relative yaw). `error` says why they could not be read.
struct PairScans {
  PointCloud source, target;
  Transform T_gt = Transform::Identity();
  double read_ms = 0;
  std::string error;
};

PairScans read_pair_scans(const EvalOptions& o, const ScanPair& p) {
  io::ReadOptions ro;
  ro.non_finite = o.drop_non_finite ? io::NonFinitePolicy::kDrop : io::NonFinitePolicy::kError;
  PairScans s;
  const auto t_read = SteadyClock::now();
  try {
    s.source = io::read_point_cloud(p.source_path, ro);
    s.target = io::read_point_cloud(p.target_path, ro);
  } catch (const std::exception& e) {
    s.error = std::string("reading the scans: ") + e.what();
  }
  s.read_ms = ms_since(t_read);
  s.T_gt = p.T_target_source;
  if (o.source_yaw_deg != 0 && s.error.empty()) {
    Transform Rz = Transform::Identity();
    Rz.linear() = geometry::rotation_from_ypr(o.source_yaw_deg * M_PI / 180.0, 0, 0);
    s.source = transformed(s.source, Rz);
    s.T_gt = p.T_target_source * Rz.inverse();
  }
  return s;
}

// A pair's scans prepared for one preprocessing (shared by the methods that ask for it; each is charged its time).
struct Prepared {
  geometry::PreprocessOptions options;
  PointCloud source, target;
  double ms = 0;
  std::string error;
};

Prepared prepare_for(const PairScans& scans, const geometry::PreprocessOptions& po, uint64_t seed) {
  Prepared x;
  x.options = po;
  const auto t0 = SteadyClock::now();
  try {
    geometry::PreprocessOptions s = po;
    s.seed = seed;  // the pair's own seeds, so that its samples do not depend on the order of pairs
    geometry::PreparedPair prepared_pair = prepare_pair(scans.source, scans.target, s);
    x.source = std::move(prepared_pair.source);
    x.target = std::move(prepared_pair.target);
  } catch (const std::exception& e) {
    x.error = std::string("preprocessing (voxel ") + std::to_string(po.voxel_size_m) + " m): " + e.what();
  }
  x.ms = ms_since(t0);
  return x;
}

// One method's record of a pair: its estimate scored against the truth, or why there is none.
PairRecord register_and_score(RegistrationMethod& method, const std::string& name, const std::string& id,
                              const Prepared& in, const Transform& T_gt, const geometry::SuccessCriteria& criteria) {
  PairRecord r;
  r.id = id;
  r.method = name;
  const auto t0 = SteadyClock::now();
  try {
    const RegistrationResult res = method.register_pair(in.source, in.target);
    r.time_method_ms = ms_since(t0);
    r.valid = res.valid;
    r.confidence = res.confidence;
    r.inliers = res.inliers;
    r.overlap = res.verification.overlap;
    r.constraint = res.verification.constraint;
    r.slip_ratio = res.verification.slip_ratio;
    r.turn_ratio = res.verification.turn_ratio;
    if (res.valid || res.declined) {
      // A declined estimate keeps its errors, so that the validity flag itself can be scored; it counts as a
      // failure all the same (to_pair_error).
      const geometry::PairError e = geometry::evaluate_pair(res.T_target_source, T_gt, criteria);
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
  return r;
}

// Every method of `needed` on pair `p`; each record is appended to pairs.csv as soon as it exists.
void run_pair(const EvalOptions& o, EvalPlan& plan, const ScanPair& p, const std::vector<std::size_t>& needed,
              PairsCsvAppender& csv, EvalRecords& records, EvalReport& report) {
  auto keep = [&](const PairRecord& r) {
    csv.append(r);
    records.add(r);
    ++report.rows_run;
  };
  auto failure = [&](std::size_t m, const std::string& why, double e2e_ms) {
    PairRecord r;
    r.id = p.id;
    r.method = o.methods[m];
    r.error = why;
    r.time_end_to_end_ms = e2e_ms;
    keep(r);
  };
  const PairScans scans = read_pair_scans(o, p);
  if (!scans.error.empty()) {
    for (std::size_t m : needed) failure(m, scans.error, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  std::vector<Prepared> prepared;
  const uint64_t seed = eval_pair_seed(p.id, o.seed);
  for (std::size_t m : needed) {
    const geometry::PreprocessOptions po = plan.methods[m]->preprocessing();
    auto it = std::find_if(prepared.begin(), prepared.end(),
                           [&](const Prepared& x) { return same_preprocessing(x.options, po); });
    if (it == prepared.end()) {
      prepared.push_back(prepare_for(scans, po, seed));
      it = prepared.end() - 1;
    }
    if (!it->error.empty()) {
      failure(m, it->error, std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    PairRecord r = register_and_score(*plan.methods[m], o.methods[m], p.id, *it, scans.T_gt, o.criteria);
    r.time_end_to_end_ms = scans.read_ms + it->ms + r.time_method_ms;
    keep(r);
  }
}

}  // namespace

EvalReport run_evaluation(const EvalOptions& o, const MethodRegistry& registry) {
  EvalPlan plan = plan_evaluation(o, registry);
  prepare_out_dir(o, plan.options);
  PairsCsvAppender csv((fs::path(o.out_dir) / "pairs.csv").string());
  EvalRecords records = resumed_records(o, plan, csv);
  EvalReport report;
  report.pairs = plan.pairs.size();
  report.rows_resumed = records.records.size();

  // Each pair's methods with work left. The bar counts the pairs with work left, so that a resumed run's rate and
  // ETA are not flattered by skipped pairs.
  std::vector<std::vector<std::size_t>> needed(plan.pairs.size());
  std::size_t pairs_todo = 0;
  for (std::size_t k = 0; k < plan.pairs.size(); ++k) {
    for (std::size_t m = 0; m < plan.methods.size(); ++m)
      if (!records.done.count({plan.pairs[k].id, o.methods[m]})) needed[k].push_back(m);
    pairs_todo += needed[k].empty() ? 0 : 1;
  }
  std::unique_ptr<ProgressBar> bar;
  if (o.progress && pairs_todo > 0) bar = std::make_unique<ProgressBar>("eval", pairs_todo);
  std::size_t pairs_done = 0;
  for (std::size_t k = 0; k < plan.pairs.size(); ++k) {
    if (needed[k].empty()) continue;
    run_pair(o, plan, plan.pairs[k], needed[k], csv, records, report);
    ++pairs_done;
    if (bar) bar->update(pairs_done, status_line(o.methods, records.n_done, records.n_ok));
  }
  if (bar) bar->finish(status_line(o.methods, records.n_done, records.n_ok));

  report.complete = records.records.size() == plan.pairs.size() * plan.methods.size();
  report.summaries = summarize_records(records.records, o.methods, eval_detail::labels_of(plan.options, o.methods),
                                       o.criteria, o.curves);
  eval_detail::write_reports(o.out_dir, report.summaries, plan.options, plan.pairs.size(), report.complete, o.curves,
                             o.plots, report.table_markdown);
  return report;
}

}  // namespace hdmnet
