#include "hdmnet/eval/calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iterator>
#include <string>
#include <string_view>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/viz/plot.h"

namespace hdmnet {

namespace {

// Each test as VerificationOptions applies it: whether record r fails it at threshold t (NaN never fails).
bool fails_overlap(const PairRecord& r, double t) { return r.overlap < t; }
bool fails_slip(const PairRecord& r, double t) { return r.slip_ratio >= t; }
bool fails_turn(const PairRecord& r, double t) { return r.turn_ratio >= t; }
bool fails_constraint(const PairRecord& r, double t) { return r.constraint < t; }

using Test = bool (*)(const PairRecord&, double);
// Each test's predicate, by the test's name; in the order of kVerificationThresholds, which the assertion proves.
struct NamedTest {
  std::string_view test;
  Test fails;
};
constexpr std::array<NamedTest, 4> kFails = {
    {{"overlap", fails_overlap}, {"slip", fails_slip}, {"turn", fails_turn}, {"constraint", fails_constraint}}};
constexpr bool same_order() {
  if (kFails.size() != kVerificationThresholds.size()) return false;
  for (std::size_t i = 0; i < kFails.size(); ++i)
    if (kFails[i].test != kVerificationThresholds[i].test) return false;
  return true;
}
static_assert(same_order(), "kFails must list the tests in the order of kVerificationThresholds");

bool meets(const geometry::SuccessCriteria& criteria, const PairRecord& r) { return criteria.met(r.rte_m, r.rre_deg); }

}  // namespace

ConfidenceCalibration calibrate_min_confidence(const std::vector<PairRecord>& records, const std::string& method,
                                               const geometry::SuccessCriteria& criteria, double max_success_declined) {
  if (!(max_success_declined >= 0 && max_success_declined <= 1))
    throw Error("calibrate: the share of successes that may be declined must be in [0, 1]");
  std::vector<std::pair<double, bool>> scored;  // (confidence, success)
  for (const auto& r : records) {
    if (r.method != method || !r.has_estimate || !std::isfinite(r.confidence)) continue;
    scored.emplace_back(r.confidence, meets(criteria, r));
  }
  if (scored.empty()) throw Error("calibrate: no record of '" + method + "' with an estimate and a confidence");
  std::sort(scored.begin(), scored.end());
  ConfidenceCalibration c;
  c.pairs = scored.size();
  for (const auto& s : scored) c.failures += !s.second;
  const std::size_t successes = c.pairs - c.failures;
  std::vector<double> good;  // ascending, as scored
  for (const auto& s : scored)
    if (s.second) good.push_back(s.first);
  if (!good.empty())
    c.accept_confidence =
        good.size() % 2 ? good[good.size() / 2] : 0.5 * (good[good.size() / 2 - 1] + good[good.size() / 2]);
  // Candidate thresholds: 0 (decline nothing) and each distinct confidence (decline everything below it).
  std::vector<double> candidates = {0.0};
  for (const auto& s : scored)
    if (s.first > candidates.back()) candidates.push_back(s.first);
  double best = 0;
  std::size_t below = 0, fail_below = 0;
  for (double t : candidates) {
    while (below < scored.size() && scored[below].first < t) fail_below += !scored[below++].second;
    const double ff = c.failures ? static_cast<double>(fail_below) / static_cast<double>(c.failures) : 0.0;
    const double sf = successes ? static_cast<double>(below - fail_below) / static_cast<double>(successes) : 0.0;
    c.thresholds.push_back(t);
    c.failure_fraction.push_back(ff);
    c.success_fraction.push_back(sf);
    if (c.failures && successes && sf <= max_success_declined && ff > best) {
      best = ff;
      c.min_confidence = t;
      c.failures_declined = fail_below;
      c.successes_declined = below - fail_below;
    }
  }
  return c;
}

namespace {

// A set of record indices as bits, so that each combination of thresholds costs a few word operations.
struct RowSet {
  std::vector<uint64_t> words;
  explicit RowSet(std::size_t n) : words((n + 63) / 64, 0) {}
  void insert(std::size_t i) { words[i / 64] |= uint64_t{1} << (i % 64); }
};

std::size_t count_union_and(const RowSet& a, const RowSet& b, const RowSet& c, const RowSet& d, const RowSet& e,
                            const RowSet& within, bool complement) {
  // |(a u b u c u d u e) n within|, or |within \ (a u b u c u d u e)| with `complement`.
  std::size_t n = 0;
  for (std::size_t w = 0; w < within.words.size(); ++w) {
    uint64_t u = a.words[w] | b.words[w] | c.words[w] | d.words[w] | e.words[w];
    if (complement) u = ~u;
    n += static_cast<std::size_t>(__builtin_popcountll(u & within.words[w]));
  }
  return n;
}

// Values of `good` at evenly spaced quantiles from `low` to `high` (`count` of them), distinct and ascending.
std::vector<double> quantile_candidates(std::vector<double> good, double low, double high, int count) {
  good.erase(std::remove_if(good.begin(), good.end(), [](double v) { return !std::isfinite(v); }), good.end());
  std::sort(good.begin(), good.end());
  std::vector<double> picks;
  if (good.empty()) return picks;
  for (int i = 0; i < count; ++i) {
    const double q = low + (high - low) * i / (count - 1);
    picks.push_back(
        good[std::min(good.size() - 1, static_cast<std::size_t>(q * static_cast<double>(good.size() - 1)))]);
  }
  std::sort(picks.begin(), picks.end());
  picks.erase(std::unique(picks.begin(), picks.end()), picks.end());
  return picks;
}

}  // namespace

std::vector<std::string> tests_misfitting(const std::vector<PairRecord>& records, const std::string& method,
                                          const geometry::SuccessCriteria& criteria, double min_confidence,
                                          const VerificationThresholds& thresholds, double max_success_declined) {
  std::size_t kept = 0;
  std::array<std::size_t, kVerificationThresholds.size()> declined{};
  for (const PairRecord& r : records) {
    if (r.method != method || !r.has_estimate || r.confidence < min_confidence || !meets(criteria, r)) continue;
    ++kept;
    for (std::size_t i = 0; i < declined.size(); ++i)
      declined[i] += kFails[i].fails(r, thresholds.*kVerificationThresholds[i].value);
  }
  std::vector<std::string> tests;
  for (std::size_t i = 0; i < declined.size(); ++i)
    if (static_cast<double>(declined[i]) > max_success_declined * static_cast<double>(kept))
      tests.emplace_back(kVerificationThresholds[i].test);
  return tests;
}

namespace {

// The records of `method` with an estimate; throws when there are none or they hold no verification measurements.
std::vector<const PairRecord*> estimates_of(const std::vector<PairRecord>& records, const std::string& method) {
  std::vector<const PairRecord*> rows;
  bool measured = false;
  for (const auto& r : records) {
    if (r.method != method || !r.has_estimate) continue;
    rows.push_back(&r);
    measured = measured || std::isfinite(r.overlap);
  }
  if (rows.empty()) throw Error("calibrate: no record of '" + method + "' with an estimate");
  if (!measured)
    throw Error("calibrate: the records of '" + method + "' hold no verification measurements (verify=measure)");
  return rows;
}

// Each test's candidate thresholds, in the order of kVerificationThresholds (overlap, slip, turn, constraint):
// quantiles of the successes' measurements for a chosen test, the fixed threshold alone for the others.
std::array<std::vector<double>, 4> threshold_candidates(const std::vector<const PairRecord*>& successes,
                                                        const std::vector<std::string>& tests,
                                                        const VerificationThresholds& fixed) {
  const auto chosen = [&](const char* name) { return std::find(tests.begin(), tests.end(), name) != tests.end(); };
  std::vector<double> overlaps, slips, turns, constraints;
  for (const PairRecord* r : successes) {
    overlaps.push_back(r->overlap);
    slips.push_back(r->slip_ratio);
    turns.push_back(r->turn_ratio);
    constraints.push_back(r->constraint);
  }
  // A max_ threshold declines values >= it: each pick's next value up keeps the pick. Loosest first (+inf), as 0
  // is the first overlap and constraint candidate: among equally good choices the first found, the loosest, wins,
  // so that a test which catches nothing declines nothing on new scans either.
  const auto just_above = [](std::vector<double> v) {
    for (double& x : v) x = std::nextafter(x, std::numeric_limits<double>::infinity());
    v.push_back(std::numeric_limits<double>::infinity());
    std::reverse(v.begin(), v.end());
    return v;
  };
  const auto with_zero = [](std::vector<double> v) {
    v.insert(v.begin(), 0.0);
    return v;
  };
  return {chosen("overlap") ? with_zero(quantile_candidates(overlaps, 0.0, 0.05, 26)) : std::vector{fixed.min_overlap},
          chosen("slip") ? just_above(quantile_candidates(slips, 0.95, 1.0, 26)) : std::vector{fixed.max_slip_ratio},
          chosen("turn") ? just_above(quantile_candidates(turns, 0.95, 1.0, 26)) : std::vector{fixed.max_turn_ratio},
          chosen("constraint") ? with_zero(quantile_candidates(constraints, 0.0, 0.03, 7))
                               : std::vector{fixed.min_constraint}};
}

}  // namespace

VerificationCalibration choose_verification_thresholds(const std::vector<const PairRecord*>& rows,
                                                       const geometry::SuccessCriteria& criteria,
                                                       const std::function<bool(const PairRecord&)>& declined_before,
                                                       double max_success_declined,
                                                       const std::vector<std::string>& tests,
                                                       const VerificationThresholds& fixed) {
  if (!(max_success_declined >= 0 && max_success_declined <= 1))
    throw Error("calibrate: the share of successes that may be declined must be in [0, 1]");
  for (const std::string& t : tests)
    if (std::none_of(kVerificationThresholds.begin(), kVerificationThresholds.end(),
                     [&](const VerificationThreshold& th) { return t == th.test; }))
      throw Error("calibrate: unknown verification test '" + t + "' (known: overlap, slip, turn, constraint)");
  if (rows.empty()) throw Error("calibrate: no estimate to choose the verification's thresholds on");
  const auto success = [&](const PairRecord& r) { return meets(criteria, r); };
  std::vector<const PairRecord*> successes;
  std::copy_if(rows.begin(), rows.end(), std::back_inserter(successes),
               [&](const PairRecord* r) { return success(*r); });
  const auto [o_values, s_values, t_values, c_values] = threshold_candidates(successes, tests, fixed);

  const std::size_t n = rows.size();
  const auto set_of = [&](const std::function<bool(const PairRecord&)>& pred) {
    RowSet s(n);
    for (std::size_t i = 0; i < n; ++i)
      if (pred(*rows[i])) s.insert(i);
    return s;
  };
  const auto sets_of = [&](const Test& fails, const std::vector<double>& values) {
    std::vector<RowSet> v;
    for (double t : values) v.push_back(set_of([&](const PairRecord& r) { return fails(r, t); }));
    return v;
  };
  const RowSet before = set_of(declined_before);
  const RowSet failures = set_of([&](const PairRecord& r) { return !success(r); });
  const RowSet kept = set_of([&](const PairRecord& r) { return success(r) && !declined_before(r); });
  const std::vector<RowSet> o_sets = sets_of(fails_overlap, o_values), s_sets = sets_of(fails_slip, s_values),
                            t_sets = sets_of(fails_turn, t_values), c_sets = sets_of(fails_constraint, c_values);

  VerificationCalibration c;
  c.estimates = n;
  for (std::size_t w = 0; w < failures.words.size(); ++w) {
    c.failures += static_cast<std::size_t>(__builtin_popcountll(failures.words[w]));
    c.successes_kept += static_cast<std::size_t>(__builtin_popcountll(kept.words[w]));
  }
  const auto allowed =
      static_cast<std::size_t>(std::floor(max_success_declined * static_cast<double>(c.successes_kept)));
  // Every combination of the candidates: fewest failures left valid, then fewest successes declined, within the
  // budget. When none fits it, the fixed thresholds stay with the chosen tests neutral (their first candidate: 0,
  // or +inf), and the result says what that declines.
  std::array<std::size_t, 4> pick{0, 0, 0, 0};
  auto count = [&](const std::array<std::size_t, 4>& k, const RowSet& among, bool outside) {
    return count_union_and(before, o_sets[k[0]], s_sets[k[1]], t_sets[k[2]], c_sets[k[3]], among, outside);
  };
  std::pair<std::size_t, std::size_t> best{count(pick, failures, true), count(pick, kept, false)};
  bool found = false;
  for (std::size_t oi = 0; oi < o_sets.size(); ++oi)
    for (std::size_t si = 0; si < s_sets.size(); ++si)
      for (std::size_t ti = 0; ti < t_sets.size(); ++ti)
        for (std::size_t ci = 0; ci < c_sets.size(); ++ci) {
          const std::array<std::size_t, 4> k{oi, si, ti, ci};
          const std::size_t lost = count(k, kept, false);
          if (lost > allowed) continue;
          const std::pair<std::size_t, std::size_t> key{count(k, failures, true), lost};
          if (found && !(key < best)) continue;
          found = true;
          best = key;
          pick = k;
        }
  c.min_overlap = o_values[pick[0]];
  c.max_slip_ratio = s_values[pick[1]];
  c.max_turn_ratio = t_values[pick[2]];
  c.min_constraint = c_values[pick[3]];
  c.failures_valid = best.first;
  c.successes_declined = best.second;
  return c;
}

VerificationCalibration calibrate_verification(const std::vector<PairRecord>& records, const std::string& method,
                                               const geometry::SuccessCriteria& criteria, double min_confidence,
                                               double max_success_declined, const std::vector<std::string>& tests,
                                               const VerificationThresholds& fixed) {
  return choose_verification_thresholds(
      estimates_of(records, method), criteria, [&](const PairRecord& r) { return r.confidence < min_confidence; },
      max_success_declined, tests, fixed);
}

bool passes_verification(const PairRecord& r, const VerificationThresholds& thresholds) {
  for (std::size_t i = 0; i < kFails.size(); ++i)
    if (kFails[i].fails(r, thresholds.*kVerificationThresholds[i].value)) return false;
  return true;
}

void write_calibration_png(const std::string& path, const ConfidenceCalibration& c, const std::string& title) {
  viz::Plot p;
  p.title = title;
  p.x.label = "confidence threshold (declined below it)";
  p.x.log_scale = true;
  p.y.label = "declined (%)";
  p.y.min = 0;
  p.y.max = 1;
  p.y.tick_label_scale = 100;
  viz::Series f{"failures declined", {}, {}}, s{"successes declined", {}, {}};
  for (std::size_t i = 0; i < c.thresholds.size(); ++i) {
    if (!(c.thresholds[i] > 0)) continue;  // the log axis: 0 (decline nothing) is the left end
    f.x.push_back(c.thresholds[i]);
    f.y.push_back(c.failure_fraction[i]);
    s.x.push_back(c.thresholds[i]);
    s.y.push_back(c.success_fraction[i]);
  }
  p.series = {f, s};
  if (c.min_confidence > 0) {
    viz::Series chosen{"chosen threshold", {c.min_confidence, c.min_confidence}, {0, 1}};
    chosen.dashed = true;
    p.series.push_back(chosen);
  }
  p.legend = viz::LegendPosition::kTopLeft;
  io::write_file_atomically(path, viz::render_png(p));
}

}  // namespace hdmnet
