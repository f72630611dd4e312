// The evaluation's per-pair records (OUTDIR/pairs.csv, an append-only log that makes runs resumable), their
// aggregation into the paper's Table 1 statistics and Fig. 3 recall curves (docs/guide/evaluating.md), and the
// reports built from them: summary.json, the Markdown table and the recall-curve PNGs.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet {

/// One method on one pair: one row of pairs.csv.
struct PairRecord {
  std::string id;      ///< ScanPair::id, e.g. "08/000000-000010"
  std::string method;  ///< registry name, e.g. "icp_p2pl"
  /// Errors of the estimate against the ground truth; +inf when there is no estimate (invalid result or error).
  double rte_m = std::numeric_limits<double>::infinity();
  double rre_deg = std::numeric_limits<double>::infinity();
  bool success = false;  ///< valid and within the success criteria
  bool valid = false;    ///< the method returned an estimate (RegistrationResult::valid, no exception)
  double confidence = std::numeric_limits<double>::quiet_NaN();
  std::size_t inliers = 0;
  /// Read + voxelise + sample + method, and the method alone (ms); NaN when the pair failed before the method ran.
  double time_end_to_end_ms = std::numeric_limits<double>::quiet_NaN();
  double time_method_ms = std::numeric_limits<double>::quiet_NaN();
  bool has_estimate = false;  ///< T_target_source holds what the method returned (valid, or declined)
  Transform T_target_source = Transform::Identity();
  std::string error;  ///< why it is not a valid estimate (the exception, the method's message); empty otherwise
  /// The method's message on a valid estimate (the robust mode: the hypothesis kept, or the RANSAC fallback).
  std::string note;
  /// The verification's measurements (RegistrationResult::verification); NaN where none ran.
  double overlap = std::numeric_limits<double>::quiet_NaN();
  double constraint = std::numeric_limits<double>::quiet_NaN();
  double slip_ratio = std::numeric_limits<double>::quiet_NaN();
  double turn_ratio = std::numeric_limits<double>::quiet_NaN();
};

/// The metric part of a record: an invalid record counts as an infinite error (so it fails every threshold).
geometry::PairError to_pair_error(const PairRecord& r);

/// pairs.csv: a header line, then one line per record. Columns:
/// id,method,rte_m,rre_deg,success,valid,confidence,inliers,time_end_to_end_ms,time_method_ms,T_target_source,error,
/// note,overlap,constraint,slip_ratio,turn_ratio (T_target_source: the 12 numbers of the 3x4 row-major estimate,
/// space-separated, empty without one; error and note: quoted CSV fields). Files of the earlier layouts (before the
/// note column, before the verification columns) are read (the missing fields empty or NaN) and appended to in their
/// own layout.
enum class PairsCsvLayout { kBeforeNote, kBeforeVerification, kCurrent };
std::string pairs_csv_header(PairsCsvLayout layout = PairsCsvLayout::kCurrent);
/// One line, newline included, in `layout`.
std::string format_pairs_csv_row(const PairRecord& r, PairsCsvLayout layout = PairsCsvLayout::kCurrent);

struct PairsCsvContent {
  std::vector<PairRecord> records;
  std::size_t complete_bytes = 0;  ///< length of the header and every complete line
  bool truncated_tail = false;     ///< the file ended in a partial line (an interrupted write), ignored
  PairsCsvLayout layout = PairsCsvLayout::kCurrent;  ///< the file's header
};
/// Reads pairs.csv. A missing file yields no records. A last line without its newline is ignored (the run was
/// interrupted while writing it); any other malformed line throws FileError naming the line.
PairsCsvContent read_pairs_csv(const std::string& path);

/// Appends records to pairs.csv so that an interruption can lose at most the row being written: each row goes out in
/// one write() and is flushed to disk. Opening creates the file with its header, cuts off a partial last line, and
/// takes an exclusive lock (a second process on the same OUTDIR gets an error instead of interleaved rows).
class PairsCsvAppender {
 public:
  explicit PairsCsvAppender(const std::string& path);
  ~PairsCsvAppender();
  PairsCsvAppender(const PairsCsvAppender&) = delete;
  PairsCsvAppender& operator=(const PairsCsvAppender&) = delete;
  void append(const PairRecord& r);
  /// What the file held when it was opened (complete rows only).
  const std::vector<PairRecord>& existing() const { return existing_; }

 private:
  std::string path_;
  int fd_ = -1;
  PairsCsvLayout layout_ = PairsCsvLayout::kCurrent;  ///< the file's layout (an older file keeps its own)
  std::vector<PairRecord> existing_;
};

/// Mean and median of the finite values; NaN (and n = 0) when there are none.
struct TimeStats {
  std::size_t n = 0;
  double mean_ms = std::numeric_limits<double>::quiet_NaN();
  double median_ms = std::numeric_limits<double>::quiet_NaN();
};
TimeStats time_stats(std::vector<double> values_ms);

/// Thresholds of the recall curves (paper Fig. 3): RTE 0-2 m and RRE 0-5 deg.
struct RecallCurveOptions {
  double max_rte_m = 2.0;
  double max_rre_deg = 5.0;
  int steps = 200;  ///< intervals per curve (so steps + 1 thresholds, 0 included)
  std::vector<double> rte_thresholds_m() const;
  std::vector<double> rre_thresholds_deg() const;
};

/// One method's row of Table 1 and its curves.
struct MethodSummary {
  std::string method;
  std::string label;              ///< display name ("ICP (point-to-plane)")
  geometry::ErrorSummary errors;  ///< pairs, successes, recall; RTE / RRE mean and population std over successful pairs
  std::size_t valid = 0;          ///< records with an estimate
  std::size_t failed = 0;         ///< records without one (method declined, exception, unreadable scan, ...)
  TimeStats end_to_end, method_only;
  /// The validity flag scored against the truth, over records with an estimate (valid or declined): `failures` of
  /// them miss the success criteria, the method declined `declined`, of which `declined_failures` were failures.
  /// Precision = declined_failures / declined, recall = declined_failures / failures (NaN when 0 / 0).
  struct ValidityFlag {
    std::size_t estimates = 0, failures = 0, declined = 0, declined_failures = 0;
    double precision() const;
    double recall() const;
  } flag;
  std::vector<double> recall_rte, recall_rre;  ///< at RecallCurveOptions' thresholds
  /// Recall per sequence (a pair id's part before its '/': the KITTI sequence, the nuScenes scene), in name order;
  /// empty when no id has one. Where the misses cluster says more than the mean (one scene type, one stretch).
  struct SequenceRecall {
    std::string sequence;
    std::size_t pairs = 0, successes = 0;
  };
  std::vector<SequenceRecall> by_sequence;
};

/// Aggregates records per method, in the order of `methods` (a method without records gets pairs = 0). Records are
/// taken in id order, so that any split of the same records (shards, resumed runs) gives bit-identical numbers.
/// `labels[i]` names methods[i] (empty or missing: the name). Success is recomputed from RTE / RRE / valid.
std::vector<MethodSummary> summarize_records(const std::vector<PairRecord>& records,
                                             const std::vector<std::string>& methods,
                                             const std::vector<std::string>& labels = {},
                                             const geometry::SuccessCriteria& criteria = {},
                                             const RecallCurveOptions& curves = {});

/// The Markdown table laid out like the paper's Table 1: method, RTE (m) mean ± std, RRE (deg) mean ± std, recall,
/// mean end-to-end time and mean method-only time (ms). `caption` goes above it. With pairs of more than one
/// sequence, a second table below gives each method's recall per sequence.
std::string format_table_markdown(const std::vector<MethodSummary>& summaries, const std::string& caption);

/// Draws the recall curves (one line per method): OUTDIR/recall_rte.png, recall_rre.png and both side by side in
/// recall_curves.png. `title_suffix` is appended to each title (e.g. "KITTI 08-10, 500 pairs").
struct RecallPlotOptions {
  int width_px = 800;
  int height_px = 600;
};
void write_recall_plots(const std::string& out_dir, const std::vector<MethodSummary>& summaries,
                        const RecallCurveOptions& curves, const std::string& title_suffix,
                        const RecallPlotOptions& options = {});

}  // namespace hdmnet
