// Records, their CSV form and their aggregation, checked against hand computations.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "hdmnet/core/error.h"
#include "hdmnet/eval/calibration.h"
#include "hdmnet/eval/flag_report.h"
#include "hdmnet/eval/records.h"
#include "hdmnet/methods/default_registry.h"
#include "test_util.h"

namespace hdmnet {
namespace {

const double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

PairRecord rec(const std::string& id, const std::string& method, double rte, double rre, bool valid, double e2e_ms = 10,
               double method_ms = 5) {
  PairRecord r;
  r.id = id;
  r.method = method;
  r.valid = valid;
  r.rte_m = valid ? rte : kInf;
  r.rre_deg = valid ? rre : kInf;
  r.success = valid && rte < 2 && rre < 5;
  r.time_end_to_end_ms = e2e_ms;
  r.time_method_ms = method_ms;
  if (!valid) r.error = "no estimate";
  return r;
}

TEST(Aggregation, MatchesHandComputation) {
  // Method a on 5 pairs: successes at (0.1, 1), (0.3, 2), (0.2, 3); failures: RTE 2.5 (over 2 m), an invalid one.
  // By hand: recall 3/5 = 0.6; RTE mean (0.1 + 0.3 + 0.2) / 3 = 0.2, population std
  // sqrt(((0.1-0.2)^2 + (0.3-0.2)^2 + 0) / 3) = sqrt(0.02 / 3); RRE mean 2, std sqrt((1 + 1 + 0) / 3) = sqrt(2/3).
  std::vector<PairRecord> r = {rec("p3", "a", 0.2, 3, true, 40, 30), rec("p1", "a", 0.1, 1, true, 10, 5),
                               rec("p2", "a", 0.3, 2, true, 20, 10), rec("p4", "a", 2.5, 0.5, true, 30, 20),
                               rec("p5", "a", 0, 0, false, kNaN, kNaN),
                               // method b: all fail (RRE 6 > 5)
                               rec("p1", "b", 0.1, 6, true, 100, 90)};
  RecallCurveOptions curves;
  curves.steps = 4;  // RTE thresholds 0, 0.5, 1, 1.5, 2; RRE 0, 1.25, 2.5, 3.75, 5
  const auto s = summarize_records(r, {"a", "b", "c"}, {"Method A"}, geometry::SuccessCriteria{}, curves);
  ASSERT_EQ(s.size(), 3u);
  const MethodSummary& a = s[0];
  EXPECT_EQ(a.label, "Method A");
  EXPECT_EQ(a.errors.pairs, 5u);
  EXPECT_EQ(a.errors.successes, 3u);
  EXPECT_DOUBLE_EQ(a.errors.recall, 0.6);
  EXPECT_NEAR(a.errors.rte_mean_m, 0.2, 1e-15);
  EXPECT_NEAR(a.errors.rte_std_m, std::sqrt(0.02 / 3), 1e-15);
  EXPECT_NEAR(a.errors.rre_mean_deg, 2.0, 1e-15);
  EXPECT_NEAR(a.errors.rre_std_deg, std::sqrt(2.0 / 3), 1e-15);
  EXPECT_EQ(a.valid, 4u);
  EXPECT_EQ(a.failed, 1u);
  // Times over the four finite values: end to end 10, 20, 30, 40 -> mean 25, median 25; method 5, 10, 20, 30.
  EXPECT_EQ(a.end_to_end.n, 4u);
  EXPECT_DOUBLE_EQ(a.end_to_end.mean_ms, 25);
  EXPECT_DOUBLE_EQ(a.end_to_end.median_ms, 25);
  EXPECT_DOUBLE_EQ(a.method_only.mean_ms, 16.25);
  EXPECT_DOUBLE_EQ(a.method_only.median_ms, 15);
  // Recall vs RTE (any RRE; the invalid pair never counts): < 0: 0; < 0.5: 3 of 5; ... < 2: 3 (2.5 is over).
  EXPECT_EQ(a.recall_rte, (std::vector<double>{0, 0.6, 0.6, 0.6, 0.6}));
  // Recall vs RRE: < 1.25: RRE 1 and 0.5 -> 2; < 2.5: + 2 -> 3; < 3.75: + 3 -> 4; < 5: 4.
  EXPECT_EQ(a.recall_rre, (std::vector<double>{0, 0.4, 0.6, 0.8, 0.8}));

  const MethodSummary& b = s[1];
  EXPECT_EQ(b.label, "b");
  EXPECT_EQ(b.errors.successes, 0u);
  EXPECT_TRUE(std::isnan(b.errors.rte_mean_m));  // no successful pair: no mean
  EXPECT_EQ(s[2].errors.pairs, 0u);              // a method without records
}

TEST(Aggregation, OrderOfRecordsDoesNotChangeAnyBit) {
  std::vector<PairRecord> r;
  for (int i = 0; i < 50; ++i) r.push_back(rec("p" + std::to_string(i), "a", 0.01 * i + 1e-7 * i * i, 0.1 * i, true));
  const auto s1 = summarize_records(r, {"a"});
  std::reverse(r.begin(), r.end());
  std::swap(r[3], r[17]);
  const auto s2 = summarize_records(r, {"a"});
  EXPECT_EQ(s1[0].errors.rte_mean_m, s2[0].errors.rte_mean_m);  // exact: records are taken in id order
  EXPECT_EQ(s1[0].errors.rte_std_m, s2[0].errors.rte_std_m);
  EXPECT_EQ(s1[0].errors.rre_std_deg, s2[0].errors.rre_std_deg);
}

TEST(Aggregation, CriteriaAreApplied) {
  const std::vector<PairRecord> r = {rec("p1", "a", 0.5, 1, true), rec("p2", "a", 1.5, 1, true)};
  geometry::SuccessCriteria strict;
  strict.max_rte_m = 1.0;
  EXPECT_DOUBLE_EQ(summarize_records(r, {"a"}, {}, strict)[0].errors.recall, 0.5);
  EXPECT_DOUBLE_EQ(summarize_records(r, {"a"})[0].errors.recall, 1.0);
}

TEST(TimeStats, MedianOfEvenAndOdd) {
  EXPECT_DOUBLE_EQ(time_stats({3, 1, 2}).median_ms, 2);
  EXPECT_DOUBLE_EQ(time_stats({4, 1, 3, 2}).median_ms, 2.5);
  EXPECT_EQ(time_stats({kNaN}).n, 0u);
  EXPECT_TRUE(std::isnan(time_stats({}).mean_ms));
}

TEST(PairsCsv, RoundTripsEveryField) {
  PairRecord r = rec("08/000000-000010", "ransac", 0.123456789012345678, 1.0 / 3, true, 123.456, 100.5);
  r.confidence = 0.875;
  r.inliers = 4321;
  r.has_estimate = true;
  r.T_target_source.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r.T_target_source.translation() = Eigen::Vector3d(1.0 / 7, -2, 3e-9);
  r.note = "yaw +90 deg kept, of 14 hypotheses";
  r.overlap = 0.71;
  r.constraint = 1.0 / 9;
  r.slip_ratio = 0.5;
  r.turn_ratio = 0.25;
  PairRecord bad = rec("x,\"y\"", "icp_p2p", 0, 0, false, kNaN, kNaN);
  bad.error = "reading the scans: a \"quoted\", comma\nand newline";

  test::TempDir dir;
  const std::string path = dir.file("pairs.csv");
  test::write_bytes(path, pairs_csv_header() + format_pairs_csv_row(r) + format_pairs_csv_row(bad));
  const auto content = read_pairs_csv(path);
  ASSERT_EQ(content.records.size(), 2u);
  EXPECT_FALSE(content.truncated_tail);
  const PairRecord& a = content.records[0];
  EXPECT_EQ(a.id, r.id);
  EXPECT_EQ(a.method, r.method);
  EXPECT_EQ(a.rte_m, r.rte_m);  // bit-exact (17 significant digits)
  EXPECT_EQ(a.rre_deg, r.rre_deg);
  EXPECT_TRUE(a.success && a.valid);
  EXPECT_EQ(a.confidence, 0.875);
  EXPECT_EQ(a.inliers, 4321u);
  EXPECT_EQ(a.time_end_to_end_ms, 123.456);
  ASSERT_TRUE(a.has_estimate);
  EXPECT_TRUE(a.T_target_source.isApprox(r.T_target_source, 1e-15));
  EXPECT_EQ(a.note, r.note);
  EXPECT_EQ(a.overlap, r.overlap);
  EXPECT_EQ(a.constraint, r.constraint);
  EXPECT_EQ(a.slip_ratio, r.slip_ratio);
  EXPECT_EQ(a.turn_ratio, r.turn_ratio);
  const PairRecord& b = content.records[1];
  EXPECT_EQ(b.id, "x,\"y\"");
  EXPECT_FALSE(b.valid);
  EXPECT_TRUE(std::isinf(b.rte_m));
  EXPECT_TRUE(std::isnan(b.time_method_ms));
  EXPECT_FALSE(b.has_estimate);
  EXPECT_EQ(b.error, "reading the scans: a \"quoted\", comma and newline");
  EXPECT_EQ(pairs_csv_header(),
            "id,method,rte_m,rre_deg,success,valid,confidence,inliers,time_end_to_end_ms,time_method_ms,"
            "T_target_source,error,note,overlap,constraint,slip_ratio,turn_ratio\n");
  // A file of the layout before the note column: read, notes empty, and appended to in its own layout.
  test::write_bytes(
      path, pairs_csv_header(PairsCsvLayout::kBeforeNote) + format_pairs_csv_row(r, PairsCsvLayout::kBeforeNote));
  EXPECT_EQ(test::read_bytes(path).find("note"), std::string::npos);
  {
    PairsCsvAppender old(path);
    ASSERT_EQ(old.existing().size(), 1u);
    EXPECT_EQ(old.existing()[0].note, "");
    EXPECT_EQ(old.existing()[0].rte_m, r.rte_m);
    old.append(bad);
  }
  const auto old_content = read_pairs_csv(path);
  EXPECT_EQ(old_content.layout, PairsCsvLayout::kBeforeNote);
  // The layout before the verification columns: notes kept, measurements NaN.
  test::write_bytes(path, pairs_csv_header(PairsCsvLayout::kBeforeVerification) +
                              format_pairs_csv_row(r, PairsCsvLayout::kBeforeVerification));
  const auto note_content = read_pairs_csv(path);
  EXPECT_EQ(note_content.layout, PairsCsvLayout::kBeforeVerification);
  ASSERT_EQ(note_content.records.size(), 1u);
  EXPECT_EQ(note_content.records[0].note, r.note);
  EXPECT_TRUE(std::isnan(note_content.records[0].overlap));
  ASSERT_EQ(old_content.records.size(), 2u);
  EXPECT_EQ(old_content.records[1].error, b.error);
}

TEST(PairsCsv, TruncatedLastLineIsIgnoredOtherDamageIsAnError) {
  test::TempDir dir;
  const std::string path = dir.file("pairs.csv");
  const std::string good = pairs_csv_header() + format_pairs_csv_row(rec("p1", "a", 0.1, 1, true));
  const std::string partial = format_pairs_csv_row(rec("p2", "a", 0.1, 1, true)).substr(0, 20);
  test::write_bytes(path, good + partial);
  const auto c = read_pairs_csv(path);
  EXPECT_EQ(c.records.size(), 1u);
  EXPECT_TRUE(c.truncated_tail);
  EXPECT_EQ(c.complete_bytes, good.size());

  test::write_bytes(path, good + "p3,a,0.1\n" + format_pairs_csv_row(rec("p4", "a", 0.1, 1, true)));
  try {
    read_pairs_csv(path);
    FAIL() << "expected FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_NE(std::string(e.what()).find("columns"), std::string::npos) << e.what();
  }
  test::write_bytes(path, "something,else\n");
  EXPECT_THROW(read_pairs_csv(path), FileError);
  EXPECT_TRUE(read_pairs_csv(dir.file("absent.csv")).records.empty());
}

TEST(PairsCsv, AppenderWritesHeaderCutsPartialTailAndLocks) {
  test::TempDir dir;
  const std::string path = dir.file("pairs.csv");
  {
    PairsCsvAppender app(path);
    EXPECT_TRUE(app.existing().empty());
    app.append(rec("p1", "a", 0.1, 1, true));
    EXPECT_THROW(PairsCsvAppender second(path), FileError);  // one writer per file
  }
  // Simulate an interrupted row, then resume: the partial line must go, the next row must parse.
  std::ofstream(path, std::ios::app) << "p2,a,0.1,1,1";
  {
    PairsCsvAppender app(path);
    ASSERT_EQ(app.existing().size(), 1u);
    app.append(rec("p3", "a", 0.2, 2, true));
  }
  const auto c = read_pairs_csv(path);
  ASSERT_EQ(c.records.size(), 2u);
  EXPECT_EQ(c.records[1].id, "p3");
  EXPECT_FALSE(c.truncated_tail);
}

TEST(Table, LaidOutLikeTable1) {
  const std::vector<PairRecord> r = {rec("p1", "icp", 0.1, 1, true, 400, 300), rec("p2", "icp", 0.3, 3, true, 600, 500),
                                     rec("p1", "x", 0, 0, false)};
  const auto s = summarize_records(r, {"icp", "x"}, {"ICP (point-to-plane)", "Broken"});
  const std::string t = format_table_markdown(s, "KITTI 00");
  EXPECT_NE(t.find("KITTI 00\n\n| Method | RTE (m) | RRE (°) | Recall | Time (ms) | Method time (ms) |"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("| ICP (point-to-plane) | 0.200 ± 0.100 | 2.000 ± 1.000 | 100.00% | 500 | 400 |"), std::string::npos)
      << t;
  EXPECT_NE(t.find("| Broken | – | – | 0.00% |"), std::string::npos) << t;
  EXPECT_EQ(t.find("per sequence"), std::string::npos) << t;  // ids without a sequence: no second table
}

TEST(Table, RecallPerSequenceCountedByHand) {
  // icp: 08 has 2 of 3 (one beyond 2 m), 10 has 0 of 1; x has pairs of 08 only.
  const std::vector<PairRecord> r = {
      rec("08/000000-000010", "icp", 0.1, 1, true), rec("08/000001-000011", "icp", 0.2, 1, true),
      rec("08/000002-000012", "icp", 2.5, 1, true), rec("10/000000-000010", "icp", 0.1, 1, false),
      rec("08/000000-000010", "x", 0.1, 1, true)};
  const auto s = summarize_records(r, {"icp", "x"});
  ASSERT_EQ(s[0].by_sequence.size(), 2u);
  EXPECT_EQ(s[0].by_sequence[0].sequence, "08");
  EXPECT_EQ(s[0].by_sequence[0].pairs, 3u);
  EXPECT_EQ(s[0].by_sequence[0].successes, 2u);
  EXPECT_EQ(s[0].by_sequence[1].sequence, "10");
  EXPECT_EQ(s[0].by_sequence[1].successes, 0u);
  const std::string t = format_table_markdown(s, "");
  EXPECT_NE(t.find("| Method | 08 | 10 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| icp | 66.7% (2 / 3) | 0.0% (0 / 1) |"), std::string::npos) << t;
  EXPECT_NE(t.find("| x | 100.0% (1 / 1) | – |"), std::string::npos) << t;
}

// A record with an estimate and a confidence; `declined`: the method returned it with valid = false.
PairRecord scored(const std::string& id, double rte, double confidence, bool declined = false) {
  PairRecord r = rec(id, "m", rte, 1.0, true);
  r.confidence = confidence;
  r.has_estimate = true;
  if (declined) {
    r.valid = false;
    r.success = false;
  }
  return r;
}

TEST(ValidityFlag, ScoredAgainstTheTruthByHand) {
  // Estimates: p1 success kept, p2 success declined, p3 failure (3 m) declined, p4 failure kept; p5 no estimate.
  std::vector<PairRecord> r = {scored("p1", 0.1, 0.5), scored("p2", 0.2, 0.1, true), scored("p3", 3.0, 0.05, true),
                               scored("p4", 4.0, 0.6), rec("p5", "m", 0, 0, false)};
  const MethodSummary s = summarize_records(r, {"m"}).front();
  EXPECT_EQ(s.errors.successes, 1u);  // a declined success does not count
  EXPECT_EQ(s.flag.estimates, 4u);
  EXPECT_EQ(s.flag.failures, 2u);
  EXPECT_EQ(s.flag.declined, 2u);
  EXPECT_EQ(s.flag.declined_failures, 1u);
  EXPECT_DOUBLE_EQ(s.flag.precision(), 0.5);  // 1 of the 2 declined was a failure
  EXPECT_DOUBLE_EQ(s.flag.recall(), 0.5);     // 1 of the 2 failures was declined
}

TEST(ValidityFlag, CalibrationDeclinesTheMostFailuresWithinTheBoundOnSuccesses) {
  // Confidences of successes 0.2 0.3 0.4 0.5, of failures 0.05 0.1 0.35. By hand, declining below t:
  //   t = 0.2: failures 2/3, successes 0/4; t = 0.3: 2/3, 1/4; t = 0.4: 3/3, 2/4.
  //   Bound 5%: 0.2. Bound 25%: 0.2 (0.3 catches no more failures). Bound 50%: 0.4.
  std::vector<PairRecord> r = {scored("a", 0.1, 0.2),  scored("b", 0.1, 0.3),     scored("c", 0.1, 0.4),
                               scored("d", 0.1, 0.5),  scored("e", 5.0, 0.05),    scored("f", 5.0, 0.1),
                               scored("g", 5.0, 0.35), rec("h", "m", 0, 0, false)};
  const ConfidenceCalibration c = calibrate_min_confidence(r, "m");
  EXPECT_DOUBLE_EQ(c.min_confidence, 0.2);
  EXPECT_EQ(c.pairs, 7u);
  EXPECT_EQ(c.failures, 3u);
  EXPECT_EQ(c.failures_declined, 2u);
  EXPECT_EQ(c.successes_declined, 0u);
  ASSERT_EQ(c.thresholds.size(), 8u);           // 0 and the 7 distinct confidences
  EXPECT_DOUBLE_EQ(c.accept_confidence, 0.35);  // the successes' median: (0.3 + 0.4) / 2
  EXPECT_DOUBLE_EQ(calibrate_min_confidence(r, "m", {}, 0.25).min_confidence, 0.2);
  const ConfidenceCalibration half = calibrate_min_confidence(r, "m", {}, 0.5);
  EXPECT_DOUBLE_EQ(half.min_confidence, 0.4);
  EXPECT_EQ(half.failures_declined, 3u);
  EXPECT_EQ(half.successes_declined, 2u);
  EXPECT_THROW(calibrate_min_confidence(r, "m", {}, 1.5), Error);
  // No failure at all: nothing to separate, nothing declined.
  const ConfidenceCalibration none = calibrate_min_confidence({scored("a", 0.1, 0.2), scored("b", 0.1, 0.3)}, "m");
  EXPECT_EQ(none.min_confidence, 0.0);
  EXPECT_THROW(calibrate_min_confidence(r, "other"), Error);
}

namespace {

// A record of method "m" with an estimate, its errors (success within 2 m / 5 deg) and the verification's measures.
PairRecord measured(double rte, double confidence, double overlap, double slip, double turn, double constraint) {
  PairRecord r = scored("p", rte, confidence);
  r.overlap = overlap;
  r.slip_ratio = slip;
  r.turn_ratio = turn;
  r.constraint = constraint;
  return r;
}

}  // namespace

TEST(ValidityFlag, TheVerificationsThresholdsCatchTheFailuresTheSuccessesLeaveRoomFor) {
  // 100 successes: overlap 0.60-0.99, slip ratio 0.50-0.99, turn ratio 0.30-0.79, constraint 0.10-0.20. Failures,
  // by hand: A overlaps 0.20 (below every success), B slips at 1.5 (above every success's ratio), C turns at 0.95,
  // D looks like a success on every test (no threshold can catch it), E is below the confidence threshold 0.01.
  std::vector<PairRecord> r;
  for (int i = 0; i < 100; ++i)
    r.push_back(measured(0.1, 0.5, 0.60 + 0.0039 * i, 0.50 + 0.0049 * i, 0.30 + 0.0049 * i, 0.10 + 0.001 * i));
  r.push_back(measured(4.0, 0.5, 0.20, 0.7, 0.5, 0.15));    // A
  r.push_back(measured(4.0, 0.5, 0.80, 1.5, 0.5, 0.15));    // B
  r.push_back(measured(90, 0.5, 0.80, 0.7, 0.95, 0.15));    // C
  r.push_back(measured(4.0, 0.5, 0.80, 0.7, 0.5, 0.15));    // D
  r.push_back(measured(4.0, 0.005, 0.80, 0.7, 0.5, 0.15));  // E
  const VerificationCalibration c = calibrate_verification(r, "m", {}, 0.01);
  EXPECT_EQ(c.estimates, 105u);
  EXPECT_EQ(c.failures, 5u);
  EXPECT_EQ(c.successes_kept, 100u);
  EXPECT_EQ(c.failures_valid, 1u);  // D
  EXPECT_EQ(c.successes_declined, 0u);
  EXPECT_GT(c.min_overlap, 0.20);
  EXPECT_LE(c.min_overlap, 0.60);
  EXPECT_GT(c.max_slip_ratio, 0.50 + 0.0049 * 99);
  EXPECT_LE(c.max_slip_ratio, 1.5);
  EXPECT_GT(c.max_turn_ratio, 0.30 + 0.0049 * 99);
  EXPECT_LE(c.max_turn_ratio, 0.95);

  // A failure at overlap 0.605 among successes 0.6000, 0.6039, 0.6078, ...: the lowest candidate above it is the
  // third success's overlap, which declines the two below it; a budget of 2% of 100 allows that, a budget of 0 not.
  std::vector<PairRecord> close = r;
  close[100].overlap = 0.605;
  const VerificationCalibration loose = calibrate_verification(close, "m", {}, 0.01, 0.02);
  EXPECT_EQ(loose.failures_valid, 1u);
  EXPECT_EQ(loose.successes_declined, 2u);
  EXPECT_DOUBLE_EQ(loose.min_overlap, 0.60 + 0.0039 * 2);
  const VerificationCalibration strict = calibrate_verification(close, "m", {}, 0.01, 0.0);
  EXPECT_EQ(strict.failures_valid, 2u);
  EXPECT_EQ(strict.successes_declined, 0u);

  // Without B, nothing fails the slip test: it declines nothing (the loosest of the equally good thresholds).
  std::vector<PairRecord> no_slip = r;
  no_slip[101].slip_ratio = 0.7;
  no_slip[101].overlap = 0.25;  // caught by the overlap test instead
  EXPECT_TRUE(std::isinf(calibrate_verification(no_slip, "m", {}, 0.01).max_slip_ratio));

  // Only the overlap chosen, the slip test fixed at 1.0 (catches B), the turn test fixed at none (C stays valid).
  VerificationCalibration fixed;
  fixed.max_slip_ratio = 1.0;
  const VerificationCalibration overlap_only = calibrate_verification(r, "m", {}, 0.01, 0.02, {"overlap"}, fixed);
  EXPECT_EQ(overlap_only.failures_valid, 2u);  // C and D
  EXPECT_DOUBLE_EQ(overlap_only.max_slip_ratio, 1.0);
  EXPECT_TRUE(std::isinf(overlap_only.max_turn_ratio));
  EXPECT_GT(overlap_only.min_overlap, 0.20);
  EXPECT_THROW(calibrate_verification(r, "m", {}, 0.01, 0.02, {"overlap", "spin"}), Error);

  // Which tests misfit: of the 100 kept successes, overlap < 0.65 declines 13 (0.6000 ... 0.6468) and turn >= 0.5
  // declines 59 (from 0.30 + 0.0049 * 41); slip >= 2 and constraint < 0 decline none. E (below the confidence
  // threshold) and the failures do not count.
  VerificationCalibration misfit;
  misfit.min_overlap = 0.65;
  misfit.max_slip_ratio = 2;
  misfit.max_turn_ratio = 0.5;
  EXPECT_EQ(tests_misfitting(r, "m", {}, 0.01, misfit, 0.02), (std::vector<std::string>{"overlap", "turn"}));
  EXPECT_EQ(tests_misfitting(r, "m", {}, 0.01, misfit, 0.6), std::vector<std::string>{});

  // Unmeasured records, or none of the method: errors.
  std::vector<PairRecord> plain = {scored("a", 0.1, 0.5), scored("b", 5.0, 0.5)};
  EXPECT_THROW(calibrate_verification(plain, "m", {}, 0.0), Error);
  EXPECT_THROW(calibrate_verification(r, "other", {}, 0.0), Error);
}

TEST(ValidityFlag, RecordedResultsAreScoredAndTheirThresholdsChosenAsPooled) {
  // By hand, at min_overlap 0.5: a success kept (overlap 0.9), a success the method declined, a failure the
  // overlap test declines (0.2), and a failure whose tests were not measured (NaN passes): valid.
  std::vector<PairRecord> r = {measured(0.1, 0.5, 0.9, 0.5, 0.5, 0.1), scored("d", 0.1, 0.5, true),
                               measured(4.0, 0.5, 0.2, 0.5, 0.5, 0.1), scored("n", 4.0, 0.5)};
  std::vector<const PairRecord*> rows;
  for (const auto& x : r) rows.push_back(&x);
  VerificationThresholds th;
  th.min_overlap = 0.5;
  const FlagScore s = score_flag(rows, {}, th);
  EXPECT_EQ(s.estimates, 4u);
  EXPECT_EQ(s.failures, 2u);
  EXPECT_EQ(s.failures_valid, 1u);
  EXPECT_EQ(s.successes, 2u);
  EXPECT_EQ(s.successes_declined, 1u);
  EXPECT_DOUBLE_EQ(s.precision(), 0.5);  // declined: one failure, one success
  EXPECT_DOUBLE_EQ(s.recall(), 0.5);
  EXPECT_TRUE(std::isnan(score_flag({rows[0]}, {}, th).precision()));  // nothing declined
  EXPECT_TRUE(std::isnan(score_flag({rows[0]}, {}, th).recall()));     // no failure

  // Pooled: the successes a method declined do not count against the budget, so a threshold may sit above them.
  // Successes at overlaps 0.60-0.99 kept, one at 0.30 declined by its method; a failure at 0.40 kept.
  std::vector<PairRecord> pool;
  for (int i = 0; i < 100; ++i) pool.push_back(measured(0.1, 0.5, 0.60 + 0.0039 * i, 0.5, 0.5, 0.1));
  pool.push_back(measured(0.1, 0.5, 0.30, 0.5, 0.5, 0.1));
  pool.back().valid = false;
  pool.push_back(measured(4.0, 0.5, 0.40, 0.5, 0.5, 0.1));
  std::vector<const PairRecord*> prow;
  for (const auto& x : pool) prow.push_back(&x);
  const VerificationCalibration c = choose_verification_thresholds(
      prow, {}, [](const PairRecord& x) { return !x.valid; }, 0.0);
  EXPECT_EQ(c.failures_valid, 0u);
  EXPECT_EQ(c.successes_declined, 0u);
  EXPECT_EQ(c.successes_kept, 100u);
  EXPECT_GT(c.min_overlap, 0.40);
  EXPECT_LE(c.min_overlap, 0.60);
  EXPECT_TRUE(passes_verification(pool[0], c));
  EXPECT_FALSE(passes_verification(pool.back(), c));
  EXPECT_THROW(choose_verification_thresholds({}, {}, [](const PairRecord&) { return false; }), Error);
}

TEST(Registry, UnknownMethodsAndOptionsAreErrors) {
  const MethodRegistry r = default_method_registry();
  EXPECT_TRUE(r.has("icp_p2pl") && r.has("ransac") && r.has("fgr") && r.has("icp_p2p") && r.has("identity"));
  MethodConfig c;
  try {
    r.create("icp", c);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("icp_p2p"), std::string::npos) << "lists the known methods: " << e.what();
  }
  MethodConfig typo;
  typo.settings["max_iteration"] = "5";
  EXPECT_THROW(r.create("ransac", typo), Error);
  MethodConfig bad_value;
  bad_value.settings["max_iterations"] = "many";
  EXPECT_THROW(r.create("ransac", bad_value), Error);
  MethodConfig ok;
  ok.settings["max_iterations"] = "500";
  EXPECT_NO_THROW(r.create("ransac", ok));
  EXPECT_EQ(ok.resolved().at("max_iterations"), "500");
  EXPECT_EQ(ok.resolved().at("confidence"), "0.999");  // defaults are recorded too
  MethodRegistry mine;
  mine.add("m", "M", [](MethodConfig&) { return std::unique_ptr<RegistrationMethod>(); });
  EXPECT_THROW(mine.add("m", "again", nullptr), Error);
  EXPECT_THROW(mine.create("m", c), Error);  // a factory returning nothing
  EXPECT_THROW(mine.add("a.b", "dotted", nullptr), Error);
}

}  // namespace
}  // namespace hdmnet
