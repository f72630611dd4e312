// The validity flag's threshold: the confidence below which a method's estimate is more likely a failure than not,
// chosen on records of simulated validation pairs (`hdmnet calibrate`) and stored with the model.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "hdmnet/eval/records.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/registration/verification_thresholds.h"

namespace hdmnet {

struct ConfidenceCalibration {
  /// Declining results with confidence < min_confidence declines the most failures among the thresholds that
  /// decline at most `max_success_declined` of the successes; ties go to the lowest threshold. 0 when the records
  /// hold no failure or no success (nothing to separate): then nothing is declined.
  double min_confidence = 0;
  std::size_t pairs = 0, failures = 0;  ///< records with a finite confidence and an estimate; of them, failures
  std::size_t failures_declined = 0;    ///< failures with confidence < min_confidence
  std::size_t successes_declined = 0;   ///< successes with confidence < min_confidence
  /// The median confidence of the successes (0 when there are none): a result at least this confident is as sure as
  /// a typical good registration. The robust mode accepts such a result without trying more hypotheses, and
  /// searches below it, where the wrong but not declined estimates lie.
  double accept_confidence = 0;
  /// The trade-off for the picture: at each candidate threshold, the fractions of failures and of successes declined.
  std::vector<double> thresholds, failure_fraction, success_fraction;
};

/// Calibrates on `method`'s records (success by `criteria` from their errors; records without an estimate are
/// skipped: they are failures whatever their confidence). Throws Error when no record of `method` qualifies.
/// `max_success_declined`: the share of good registrations a user gives up to catch failures (a bound, because
/// maximising Youden's J instead declined a fifth of the good pairs of a test split: docs/experiments.md "The validity
/// flag's calibration").
ConfidenceCalibration calibrate_min_confidence(const std::vector<PairRecord>& records, const std::string& method,
                                               const geometry::SuccessCriteria& criteria = {},
                                               double max_success_declined = 0.05);

/// The verification's thresholds for a model (methods/verification.h: overlap, slip, turn and constraint tests),
/// chosen on its records measured with verify=measure (`hdmnet calibrate --verification`) and stored with it: the
/// overlap a scan pair reaches depends on the sensor's beams and the model's sampling, so thresholds chosen for one
/// model decline the good results of another (a 32-beam model lost a quarter of its rural successes to the
/// 64-beam thresholds). A test that declines nothing has its neutral value (0 or +inf), as VerificationThresholds{}.
struct VerificationCalibration : VerificationThresholds {
  std::size_t estimates = 0;           ///< records of the method with an estimate
  std::size_t failures = 0;            ///< of them, outside the success criteria
  std::size_t failures_valid = 0;      ///< failures that the confidence threshold and the tests leave valid
  std::size_t successes_kept = 0;      ///< successes that the confidence threshold keeps valid
  std::size_t successes_declined = 0;  ///< of those, declined by the tests
};

/// The tests ("overlap", "slip", "turn", "constraint") whose threshold in `thresholds`, alone, declines more than
/// `max_success_declined` of `method`'s successes that its confidence keeps (confidence >= min_confidence): the ones
/// a model's scans measure differently from those the thresholds were chosen on (`hdmnet calibrate
/// --verification-tests auto` recalibrates them; on 32-beam scans, the overlap and the slip ratio).
std::vector<std::string> tests_misfitting(const std::vector<PairRecord>& records, const std::string& method,
                                          const geometry::SuccessCriteria& criteria, double min_confidence,
                                          const VerificationThresholds& thresholds, double max_success_declined);

/// Chooses the thresholds that leave the fewest failures valid while the tests decline at most
/// `max_success_declined` of the successes the confidence keeps (confidence >= min_confidence); ties go to fewer
/// successes declined. Candidates are the successes' own values near the ends of their ranges (the lowest 5% of
/// overlaps, 3% of constraints, the highest 5% of slip and turn ratios), as `hdmnet verification` picks
/// them. A record whose test was not measured (NaN) is not declined by it. Only the tests named in `tests`
/// ("overlap", "slip", "turn", "constraint") are chosen; the others keep their thresholds in `fixed`. Throws Error
/// when no record of `method` holds an estimate, when none holds the verification's measurements, or for an unknown
/// test name.
VerificationCalibration calibrate_verification(const std::vector<PairRecord>& records, const std::string& method,
                                               const geometry::SuccessCriteria& criteria, double min_confidence,
                                               double max_success_declined = 0.02,
                                               const std::vector<std::string>& tests = {"overlap", "slip", "turn",
                                                                                        "constraint"},
                                               const VerificationThresholds& fixed = {});

/// The same choice over any set of estimates, e.g. pooled from several methods and result folders (`hdmnet
/// verification`): `rows` are the records counted (each with an estimate and the verification's measurements), and
/// `declined_before(r)` says whether r is declined before the tests run (calibrate_verification: a confidence below
/// the model's threshold; on recorded results: the method did not keep it valid). The successes counted against the
/// budget are those not declined before.
VerificationCalibration choose_verification_thresholds(
    const std::vector<const PairRecord*>& rows, const geometry::SuccessCriteria& criteria,
    const std::function<bool(const PairRecord&)>& declined_before, double max_success_declined = 0.02,
    const std::vector<std::string>& tests = {"overlap", "slip", "turn", "constraint"},
    const VerificationThresholds& fixed = {});

/// Whether a record's measurements pass every test at `thresholds` (a test not measured, NaN, passes).
bool passes_verification(const PairRecord& r, const VerificationThresholds& thresholds);

/// calibration.png: failures and successes declined against the threshold, the chosen one marked.
void write_calibration_png(const std::string& path, const ConfidenceCalibration& c, const std::string& title);

}  // namespace hdmnet
