// The evaluation harness behind `hdmnet eval` and `hdmnet eval-merge`: every method on every pair of a dataset,
// scored the same way (docs/guide/evaluating.md), with resumable per-pair output, sharding and merging.
//
// OUTDIR holds: options.json (the resolved options), pairs.csv (a row per pair and method, appended as the run goes),
// summary.json (per method: pairs, recall, RTE / RRE mean and std over successful pairs, times), table.md (the
// paper's Table 1 layout), recall_rte.png / recall_rre.png / recall_curves.png (the paper's Fig. 3).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/eval/records.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/registration/method_registry.h"

namespace hdmnet {

/// Where the pairs come from.
struct DatasetOptions {
  std::string dataset = "kitti";  ///< "kitti" or "nuscenes"
  std::string root;               ///< dataset root (KITTI: holds sequences/ and poses/; nuScenes: holds samples/)
  /// HRegNet-format pair lists. KITTI: PAIRS_DIR/NN.txt per sequence (frame numbers); nuScenes: PAIRS_DIR/<split>.txt
  /// (scan paths relative to root). When empty, pairs (i, i + gap) come from the KITTI poses or the nuScenes tables.
  std::string pairs_dir;
  std::string sequences = "08-10";  ///< KITTI sequences ("08-10" or "08,09,10"): the benchmark's test split
  int gap = 0;                      ///< pairs from poses / tables: i with i + gap; 0 = 10 (KITTI) or 2 (nuScenes)
  /// > 0: pairs at every spacing from min_gap to gap (DatasetSpec::min_gap), e.g. consecutive frames as well as the
  /// benchmark's; 0: the one spacing gap.
  int min_gap = 0;
  std::string split = "test";                      ///< nuScenes list name (with pairs_dir)
  std::string nuscenes_version = "v1.0-trainval";  ///< nuScenes tables folder (without pairs_dir)
};

/// The pairs of a dataset, in a fixed order. Throws Error / FileError with what is missing (a list, a scan, the root)
/// and when no pair is found.
std::vector<ScanPair> load_eval_pairs(const DatasetOptions& options);

struct EvalOptions {
  DatasetOptions data;
  std::vector<std::string> methods;                   ///< registry names, in table order
  std::map<std::string, std::string> method_options;  ///< "ransac.max_iterations" -> "50000"
  std::string out_dir;
  std::size_t limit = 0;  ///< the first N pairs only (before sharding); 0 = all
  int threads = 1;        ///< threads inside each method (Open3D / OpenMP); pairs run one after another
  int shard_index = 0;    ///< this process evaluates pairs k with k % shard_count == shard_index
  int shard_count = 1;
  geometry::PreprocessOptions preprocess;  ///< voxel 0.3 m; num_points 16384 (KITTI) / 8192 (nuScenes)
  uint64_t seed = 0;             ///< sampling seed (mixed with each pair's id, so pairs do not depend on order)
  bool drop_non_finite = false;  ///< drop NaN / inf points of the scans instead of failing the pair
  /// Turn every source scan by this yaw (degrees, about its sensor's z axis) before registration, the ground truth
  /// adjusted: how far a method depends on the relative yaw (the robust mode's test). 0 = as recorded.
  double source_yaw_deg = 0;
  geometry::SuccessCriteria criteria;
  RecallCurveOptions curves;
  RecallPlotOptions plots;
  /// What the table caption and plot titles call the data (default "KITTI 08-10" / "nuScenes test"); presentation
  /// only, so a resumed run may change it.
  std::string title;
  bool overwrite = false;  ///< start afresh, discarding results already in out_dir
  bool progress = true;    ///< progress bar on stderr
};

struct EvalReport {
  std::vector<MethodSummary> summaries;
  std::size_t pairs = 0;         ///< pairs of this run (after --limit and sharding)
  std::size_t rows_run = 0;      ///< records computed now
  std::size_t rows_resumed = 0;  ///< records found in pairs.csv and skipped
  bool complete = false;         ///< every pair has a record for every method
  std::string table_markdown;
};

/// Runs the evaluation and writes OUTDIR. Resumes when OUTDIR already holds a run with the same options (skipping
/// the (pair, method) records in its pairs.csv); throws Error when it holds one with different options (unless
/// overwrite). A pair that fails (unreadable scan, nothing left after voxelisation, a method throwing) is recorded
/// as a failure with its reason and the run goes on. Throws Error for an unknown method or option, or no pairs.
EvalReport run_evaluation(const EvalOptions& options, const MethodRegistry& registry);

/// Merges shard outputs (each an OUTDIR of `--shard i/n`) into `out_dir`, giving the summary a single run gives.
/// Checks that the shards ran the same options and, unless allow_partial, that all n shards are there and complete.
EvalReport merge_evaluations(const std::vector<std::string>& shard_dirs, const std::string& out_dir,
                             bool allow_partial = false);

/// One run of a comparison: an `hdmnet eval` output folder and its label (empty: the folder's name).
struct ComparedRun {
  std::string dir, label;
};

/// Puts one method's records from several complete runs over the same pairs side by side in `out_dir` (summary.json,
/// table.md, recall curves): e.g. the variants of Table 2, each a model evaluated as `hdmnet`. Throws Error when the
/// runs differ in anything that changes a record but the method's options (data, sampling, criteria), or when one
/// lacks records.
EvalReport compare_evaluations(const std::vector<ComparedRun>& runs, const std::string& method,
                               const std::string& out_dir, const std::string& title = "");

/// "2/8" -> (2, 8), 0-based; throws Error unless 0 <= i < n.
std::pair<int, int> parse_shard(const std::string& text);

/// The seed of pair `id`'s sampling: the run's seed mixed with a hash of the id (FNV-1a), so that a pair's samples do
/// not depend on which shard or run evaluates it.
uint64_t eval_pair_seed(const std::string& id, uint64_t seed);

}  // namespace hdmnet
