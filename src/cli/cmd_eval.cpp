// hdmnet eval: every method on every pair of a dataset, scored alike (paper Table 1 and Fig. 3);
// hdmnet eval-merge: shard outputs into one summary.
#include <algorithm>
#include <cstdio>
#include <thread>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/methods/default_registry.h"

namespace hdmnet::cli {

namespace {

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = std::min(s.find(',', start), s.size());
    const std::string item = s.substr(start, end - start);
    if (!item.empty()) out.push_back(item);
    start = end + 1;
  }
  return out;
}

// The table, the files written (eval-compare writes no pairs.csv: its records stay in the runs it compares), and
// notes on completeness and on the validity flag.
void print_outputs(const std::string& out, const EvalReport& r, bool pairs_csv = true) {
  std::printf("\n%s\n", r.table_markdown.c_str());
  std::printf("wrote %s/{%ssummary.json, table.md, options.json, recall_rte.png, recall_rre.png, recall_curves.png}\n",
              out.c_str(), pairs_csv ? "pairs.csv, " : "");
  if (!r.complete) std::printf("note: the run is incomplete (not every pair has a record for every method)\n");
  for (const auto& s : r.summaries) {  // the validity flag of the methods that declined some estimates
    if (!s.flag.declined) continue;
    std::printf(
        "%s declined %zu of its %zu estimates: %zu of the %zu failures (flag recall %.1f%%), precision %.1f%%\n",
        s.label.c_str(), s.flag.declined, s.flag.estimates, s.flag.declined_failures, s.flag.failures,
        100 * s.flag.recall(), 100 * s.flag.precision());
  }
}

struct EvalArgs {
  EvalArgs() { o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }
  EvalOptions o;
  std::string methods = "icp_p2p,icp_p2pl,fgr,ransac";
  std::string shard = "0/1";
  std::vector<std::string> method_options;
  std::string model;
  std::size_t num_points = 0;
  std::string voxel_mode = "first";
  bool no_progress = false;
  bool list_methods = false;
};

// The pairs: which dataset, which sequences or lists, which spacings.
void add_data_options(CLI::App* sub, EvalArgs& a) {
  sub->add_option("--dataset", a.o.data.dataset, "kitti or nuscenes")
      ->check(CLI::IsMember({"kitti", "nuscenes"}))
      ->capture_default_str();
  sub->add_option("--root", a.o.data.root, "Dataset root (KITTI: sequences/ and poses/; nuScenes: samples/)");
  sub->add_option("--pairs-dir", a.o.data.pairs_dir,
                  "HRegNet-format pair lists (KITTI: DIR/NN.txt; nuScenes: DIR/<split>.txt). Without it: pairs "
                  "(i, i+gap) from the KITTI poses or the nuScenes tables");
  sub->add_option("--sequences", a.o.data.sequences, "KITTI sequences, e.g. 08-10 or 08,09,10")->capture_default_str();
  sub->add_option("--gap", a.o.data.gap,
                  "Pairs from poses (KITTI) or tables (nuScenes): i with i+gap (0 = 10 KITTI, 2 nuScenes)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--min-gap", a.o.data.min_gap,
                  "With pairs from poses or tables: every spacing from this to --gap (e.g. 1: consecutive frames too)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--split", a.o.data.split, "nuScenes pair list name: PAIRS_DIR/<split>.txt")->capture_default_str();
  sub->add_option("--nuscenes-version", a.o.data.nuscenes_version,
                  "nuScenes tables folder under --root, used without --pairs-dir")
      ->capture_default_str();
}

// The methods, their settings and the model.
void add_method_options(CLI::App* sub, EvalArgs& a) {
  sub->add_option("--methods", a.methods, "Comma-separated methods (see --list-methods)")->capture_default_str();
  sub->add_option("--method-option", a.method_options,
                  "METHOD.KEY=VALUE, repeatable, e.g. ransac.max_iterations=50000 (keys: docs/reference/cpp_api.md)");
  sub->add_option("--model", a.model,
                  "HDMNet checkpoint for --methods hdmnet / hdmnet_icp (same as "
                  "--method-option hdmnet.model=PATH; default: the shipped models/hdmnet_kitti.pt)");
}

// Where the results go, which pairs of the list, the input preparation and the criteria.
void add_run_options(CLI::App* sub, EvalArgs& a) {
  sub->add_option("--out", a.o.out_dir, "Output folder (resumed when it holds the same run)");
  sub->add_option("--limit", a.o.limit, "Evaluate the first N pairs only (0 = all)")->capture_default_str();
  sub->add_option("--threads", a.o.threads, "Threads inside each method (pairs run one after another)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--shard", a.shard, "I/N: evaluate pairs k with k % N == I (0-based), merge with eval-merge")
      ->capture_default_str();
  sub->add_option("--voxel", a.o.preprocess.voxel_size_m, "Voxel size in metres")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--voxel-mode", a.voxel_mode, "first (one original point per voxel) or centroid")
      ->capture_default_str();
  sub->add_option("--num-points", a.num_points, "Points per cloud after sampling (0 = 16384 KITTI, 8192 nuScenes)")
      ->capture_default_str();
  sub->add_option("--seed", a.o.seed, "Seed of the random sampling (mixed with each pair's id)")->capture_default_str();
  sub->add_option("--max-rte", a.o.criteria.max_rte_m, "Success threshold on RTE, metres")->capture_default_str();
  sub->add_option("--max-rre", a.o.criteria.max_rre_deg, "Success threshold on RRE, degrees")->capture_default_str();
  sub->add_option("--title", a.o.title,
                  "Name of the data in the table caption and plot titles (default: KITTI "
                  "08-10, nuScenes test, ...)");
  sub->add_option("--source-yaw-deg", a.o.source_yaw_deg,
                  "Turn each source scan by this yaw (degrees, about the sensor's z axis) before registering; the "
                  "ground truth is adjusted (tests how a method copes with relative yaw)")
      ->capture_default_str();
  sub->add_flag("--drop-non-finite", a.o.drop_non_finite, "Drop NaN / inf points instead of failing the pair");
  sub->add_flag("--overwrite", a.o.overwrite, "Discard results already in --out and start afresh");
  sub->add_flag("--no-progress", a.no_progress, "No progress output");
  sub->add_flag("--list-methods", a.list_methods, "List the methods of this build and exit");
}

// The evaluation's options from the command line: the methods, the shard, the method settings and the model.
EvalOptions eval_options(const EvalArgs& a) {
  if (a.o.data.root.empty()) throw Error("eval: --root is required");
  if (a.o.out_dir.empty()) throw Error("eval: --out is required");
  EvalOptions o = a.o;
  o.methods = split_commas(a.methods);
  const auto [i, n] = parse_shard(a.shard);
  o.shard_index = i;
  o.shard_count = n;
  for (const auto& kv : a.method_options) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--method-option must be METHOD.KEY=VALUE, got '" + kv + "'");
    o.method_options[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  // --model applies to every selected method built on HDMNet (method_uses_model); without it they get
  // the shipped model (resolve_model), unless --method-option names another.
  const std::string model = a.model.empty() ? resolve_model("") : a.model;
  bool used = false;
  for (const std::string& m : o.methods)
    if (method_uses_model(m)) {
      // nuScenes scans are in LIDAR_TOP's axes (x right, y forward), the network's are KITTI's.
      if (o.data.dataset == "nuscenes" && !o.method_options.count(m + ".sensor_mounting"))
        o.method_options[m + ".sensor_mounting"] = "nuscenes";
      used = true;
      if (a.model.empty() && o.method_options.count(m + ".model")) continue;
      o.method_options[m + ".model"] = model;
    }
  if (!a.model.empty() && !used)
    throw Error(
        "--model is for the methods hdmnet, hdmnet_icp, hdmnet_icp_fast and hdmnet_robust; none is among "
        "--methods");
  o.preprocess.voxel_mode = geometry::parse_voxel_mode(a.voxel_mode);
  o.preprocess.num_points = a.num_points ? a.num_points : (o.data.dataset == "nuscenes" ? 8192 : 16384);
  o.progress = !a.no_progress;
  return o;
}

// Evaluates as the command line says (or lists the methods).
int run_eval(const EvalArgs& a) {
  configure_libraries(a.o.threads);  // LibTorch's count is process-wide: set here, not per call
  const MethodRegistry registry = default_method_registry();
  if (a.list_methods) {
    for (const auto& n : registry.names()) std::printf("%-10s %s\n", n.c_str(), registry.label(n).c_str());
    return 0;
  }
  const EvalOptions o = eval_options(a);
  const EvalReport r = run_evaluation(o, registry);
  if (r.rows_resumed)
    std::printf("resumed: %zu records were already in %s/pairs.csv, %zu computed now\n", r.rows_resumed,
                o.out_dir.c_str(), r.rows_run);
  print_outputs(o.out_dir, r);
  return 0;
}

}  // namespace

Command add_eval_command(CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  CLI::App* sub = app.add_subcommand(
      "eval", "Evaluate registration methods on a dataset: pairs.csv, summary.json, Table 1 and recall curves");
  add_data_options(sub, *a);
  add_method_options(sub, *a);
  add_run_options(sub, *a);
  return {sub, [a] { return run_eval(*a); }};
}

Command add_eval_merge_command(CLI::App& app) {
  struct Args {
    std::string out;
    std::vector<std::string> shards;
    bool allow_partial = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("eval-merge", "Merge the outputs of `hdmnet eval --shard i/n` runs");
  sub->add_option("--out", a->out, "Output folder of the merged run")->required();
  sub->add_option("SHARD_OUTDIR", a->shards, "The --out folders of the shards")->required();
  sub->add_flag("--allow-partial", a->allow_partial, "Merge even when shards are missing or incomplete");
  return {sub, [a] {
            const EvalReport r = merge_evaluations(a->shards, a->out, a->allow_partial);
            std::printf("merged %zu shard folders: %zu pairs, %zu records\n", a->shards.size(), r.pairs,
                        r.rows_resumed);
            print_outputs(a->out, r);
            return 0;
          }};
}

Command add_eval_compare_command(CLI::App& app) {
  struct Args {
    std::string out, method = "hdmnet", title;
    std::vector<std::string> runs;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "eval-compare",
      "Put one method's results from several `hdmnet eval` runs over the same pairs side by side (e.g. the models of "
      "an ablation): one table and one set of recall curves");
  sub->add_option("--out", a->out, "Output folder: summary.json, table.md, recall curves")->required();
  sub->add_option("--method", a->method, "The method whose records are compared")->capture_default_str();
  sub->add_option("--title", a->title, "Title of the table and the curves (default: the first run's)");
  sub->add_option("RUN", a->runs, "OUTDIR or OUTDIR=LABEL of each run, in the table's order")->required();
  return {
      sub, [a] {
        std::vector<ComparedRun> runs;
        for (const auto& r : a->runs) {
          const auto eq = r.find('=');
          runs.push_back(eq == std::string::npos ? ComparedRun{r, ""} : ComparedRun{r.substr(0, eq), r.substr(eq + 1)});
        }
        print_outputs(a->out, compare_evaluations(runs, a->method, a->out, a->title), /*pairs_csv=*/false);
        return 0;
      }};
}

}  // namespace hdmnet::cli
