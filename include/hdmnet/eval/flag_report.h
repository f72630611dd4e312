// The valid flag scored on result folders of `hdmnet eval` run with `--method-option METHOD.verify=measure`: how many
// wrong results it leaves valid and how many correct ones it declines, per folder and method, or per set and yaw of
// the source's turn (experiments/verification/run.sh), with the thresholds given or chosen on the folders.
#pragma once

#include <string>
#include <vector>

#include "hdmnet/eval/records.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/registration/verification_thresholds.h"

namespace hdmnet {

/// A result folder's records that hold an estimate (a result without one is not flagged), of the methods asked for.
struct FolderRecords {
  std::string folder;  ///< as given, without a trailing '/'
  std::vector<PairRecord> records;
};

/// Reads FOLDER/pairs.csv of each folder (sorted, each once); `methods` empty: every method. Throws FileError when a
/// pairs.csv is missing or holds no verification measurements.
std::vector<FolderRecords> read_verified_folders(const std::vector<std::string>& folders,
                                                 const std::vector<std::string>& methods);

/// Every record of the folders, for choose_verification_thresholds (calibration.h).
std::vector<const PairRecord*> all_records(const std::vector<FolderRecords>& folders);

/// A record is reported valid when the method kept it (PairRecord::valid) and it passes every test at the
/// thresholds; a failure is a record outside the success criteria.
struct FlagScore {
  std::size_t estimates = 0, failures = 0, failures_valid = 0, successes = 0, successes_declined = 0;
  double precision() const;  ///< of the results declined, the share that are failures; NaN when none is
  double recall() const;     ///< of the failures, the share declined; NaN without failures
};
FlagScore score_flag(const std::vector<const PairRecord*>& rows, const geometry::SuccessCriteria& criteria,
                     const VerificationThresholds& thresholds);

/// Markdown: one row per folder and method, then all of them.
std::string flag_table(const std::vector<FolderRecords>& folders, const geometry::SuccessCriteria& criteria,
                       const VerificationThresholds& thresholds);

/// Markdown for folders named SET/yawDEG (others count as yaw 0 of the set named by the folder): a table with a
/// cell per yaw for each set and method ("failures valid/failures; successes declined/successes"), then one with
/// each set and method's precision and recall over every yaw and the successes declined at yaw 0 and over all.
std::string flag_tables_by_yaw(const std::vector<FolderRecords>& folders, const geometry::SuccessCriteria& criteria,
                               const VerificationThresholds& thresholds);

}  // namespace hdmnet
