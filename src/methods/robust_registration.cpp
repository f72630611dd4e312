// The robust mode (include/hdmnet/methods/robust_registration.h).
#include "hdmnet/methods/robust_registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/model/methods.h"

namespace hdmnet {

namespace {

// A seed of each pair's own from the clouds' sizes, so that a pair's samplings depend neither on which pairs came
// before it nor on the axes the scans are in (a hash of the coordinates changes with the mounting).
uint64_t size_seed(const PointCloud& source, const PointCloud& target) {
  const uint64_t sizes[2] = {source.size(), target.size()};
  return fnv1a(sizes, sizeof sizes);
}

// The rotation by `yaw_deg` about the sensor's vertical axis (the z axis through the origin: the network works in
// the sensor's frame, so turning about the sensor leaves the translation to estimate as it was; turning about the
// cloud's centroid moved it by metres and doubled the error on real pairs).
Transform yaw_about_sensor(double yaw_deg) {
  Transform H = Transform::Identity();
  H.linear() = geometry::rotation_from_ypr(yaw_deg * M_PI / 180.0, 0, 0);
  return H;
}

struct Hypothesis {
  std::string label;
  Transform H = Transform::Identity();  ///< applied to the source before the network (identity: none)
};

// The hypotheses tried so far and the network's answers to them, in the order tried.
struct Search {
  std::vector<PointCloud> sources;  // the source's samplings
  PointCloud target;                // the target's one sampling
  std::vector<Hypothesis> hypotheses;
  std::vector<RegistrationResult> results;
  std::size_t best = 0;  // the most confident (the first of equals)
  double network_ms = 0;
  std::map<std::string, double> stages;  // "samplings", "yaw_hypotheses"

  void add(std::vector<RegistrationResult> more) {
    for (RegistrationResult& r : more) results.push_back(std::move(r));
    for (std::size_t i = 0; i < results.size(); ++i)
      if (results[i].confidence > results[best].confidence) best = i;
  }
};

// Step 1: `samplings` samplings of the source (seeds as prepare_pair's: source s, target s + 1) against one of the
// target, batched.
Search search_samplings(model::HDMNetRegistration& network, const RobustRegistrationOptions& o,
                        const PointCloud& source, const PointCloud& target) {
  const auto t0 = SteadyClock::now();
  const std::size_t n = network.preprocessing().num_points;
  const uint64_t seed = o.seed ^ size_seed(source, target);
  Search s;
  s.target = random_sample(target, n, seed + 1);
  for (int k = 0; k < o.samplings; ++k) {
    s.sources.push_back(random_sample(source, n, seed + 2 * static_cast<uint64_t>(k)));
    s.hypotheses.push_back({"sampling " + std::to_string(k + 1), Transform::Identity()});
  }
  s.add(network.register_sources(s.sources, s.target, o.batch_size));
  s.network_ms = s.stages["samplings"] = ms_since(t0);
  return s;
}

// The accept bar: the model's calibrated median confidence of good registrations; without one, the validity
// threshold (then only the samplings' agreement decides whether to search).
double accept_bar(const model::HDMNetRegistration& network, const RobustRegistrationOptions& o) {
  double accept = o.accept_confidence;
  if (std::isnan(accept)) accept = network.accept_confidence();
  if (std::isnan(accept)) accept = network.min_confidence();
  return accept;
}

// Do the samplings agree? A sure registration does not depend on the sampling, a wrong one usually does. The most
// confident estimate needs one other sampling within agree_rte_m / agree_rre_deg (a majority of 3: one sampling gone
// astray does not make the search necessary; all astray does).
struct Agreement {
  bool agree = false;
  std::string text;  // for the message
};

Agreement agreement_of(const Search& s, const RobustRegistrationOptions& o) {
  int agreeing = 0;
  double spread_m = 0, spread_deg = 0;
  const Transform& best = s.results[s.best].T_target_source;
  for (std::size_t i = 0; i < s.results.size(); ++i) {
    const double dm = geometry::rte_m(s.results[i].T_target_source, best);
    const double dd = geometry::rre_deg(s.results[i].T_target_source, best);
    spread_m = std::max(spread_m, dm);
    spread_deg = std::max(spread_deg, dd);
    if (i != s.best && dm <= o.agree_rte_m && dd <= o.agree_rre_deg) ++agreeing;
  }
  char text[160];
  std::snprintf(text, sizeof text, "%d of the other %d samplings agree with it; all within %.2f m, %.2f deg", agreeing,
                o.samplings - 1, spread_m, spread_deg);
  return {o.samplings == 1 || agreeing >= 1, text};
}

// Step 2: perhaps a relative yaw beyond what the network was trained for. The turns are about the vertical axis of
// the network's axes (z), mapped into the scans' axes by `to_scan`.
template <typename ToScan>
void search_yaws(model::HDMNetRegistration& network, const RobustRegistrationOptions& o, const ToScan& to_scan,
                 Search& s) {
  const auto t1 = SteadyClock::now();
  std::vector<PointCloud> turned;
  for (double yaw = o.yaw_step_deg; yaw < 360 - 1e-9; yaw += o.yaw_step_deg) {
    char label[48];
    std::snprintf(label, sizeof label, "yaw %+.0f deg", yaw > 180 ? yaw - 360 : yaw);
    s.hypotheses.push_back({label, to_scan(yaw_about_sensor(yaw))});
    turned.push_back(transformed(s.sources.front(), s.hypotheses.back().H));
  }
  s.add(network.register_sources(turned, s.target, o.batch_size));
  const double ms = ms_since(t1);
  s.stages["yaw_hypotheses"] = ms;
  s.network_ms += ms;
}

}  // namespace

RobustRegistration::RobustRegistration(std::unique_ptr<model::HDMNetRegistration> network,
                                       std::unique_ptr<RegistrationMethod> fallback,
                                       const RobustRegistrationOptions& options,
                                       std::optional<VerificationOptions> verification)
    : network_(std::move(network)),
      fallback_(std::move(fallback)),
      options_(options),
      verify_(verification.has_value()),
      verification_(verification.value_or(VerificationOptions())) {
  if (!network_) throw Error("hdmnet_robust: no network");
  if (options_.samplings < 1) throw Error("hdmnet_robust: samplings must be at least 1");
  if (!(options_.yaw_step_deg >= 0) || options_.yaw_step_deg >= 360)
    throw Error("hdmnet_robust: yaw_step_deg must be in [0, 360)");
  if (options_.batch_size < 1) throw Error("hdmnet_robust: batch_size must be at least 1");
}

geometry::PreprocessOptions RobustRegistration::preprocessing() const {
  geometry::PreprocessOptions p = network_->preprocessing();
  p.num_points = 0;  // voxelised only: register_pair draws the samplings
  return p;
}

RegistrationResult RobustRegistration::register_pair(const PointCloud& source, const PointCloud& target) {
  const auto t0 = SteadyClock::now();
  // The network takes the scans in their own axes and applies the sensor's mounting itself; everything else here
  // (the yaw hypotheses, the fallback, the verification) is done in the network's axes, so that the same scans give
  // the same answer in any mounting. M maps the scans' axes to the network's.
  const Transform M = network_->T_network_scan();
  const bool mounted = !M.isApprox(Transform::Identity(), 1e-12);
  auto to_scan = [&](const Transform& T) { return mounted ? Transform(M.inverse() * T * M) : T; };

  Search search = search_samplings(*network_, options_, source, target);
  const double accept = accept_bar(*network_, options_);
  const Agreement agreement = agreement_of(search, options_);
  const RegistrationResult& first = search.results[search.best];
  if (!(first.valid && first.confidence >= accept && agreement.agree) && options_.yaw_step_deg > 0)
    search_yaws(*network_, options_, to_scan, search);  // less sure than a typical good registration

  RegistrationResult r = search.results[search.best];
  // The network registered H * source: T_target_source = T' * H.
  r.T_target_source = r.T_target_source * search.hypotheses[search.best].H;
  char text[320];
  std::snprintf(text, sizeof text,
                "%s kept: the most confident of %zu hypotheses (confidence %.4g, accept bar %.4g; %s)",
                search.hypotheses[search.best].label.c_str(), search.results.size(), r.confidence, accept,
                agreement.text.c_str());
  // The accept bar only decides whether to search; the most confident hypothesis is kept when the network did not
  // decline it and it passes the verification. (Sending every one below the bar to RANSAC sent most nuScenes pairs
  // there, where RANSAC is less accurate than the network, and passed RANSAC's answer on unchecked.)
  bool confident = r.valid;
  double verification_ms = 0, fallback_ms = 0;
  std::string why_not = r.valid ? "" : "; " + r.message;
  // The verification of an estimate, on the clouds the network took, in its axes (copies only when mounted).
  auto verify = [&](RegistrationResult& x) {
    if (!verify_) return;
    const auto tv = SteadyClock::now();
    if (mounted) {
      const Transform T_scan = x.T_target_source;
      x.T_target_source = Transform(M * T_scan * M.inverse());
      verify_result(x, transformed(search.sources.front(), M), transformed(search.target, M), verification_);
      x.T_target_source = T_scan;
    } else {
      verify_result(x, search.sources.front(), search.target, verification_);
    }
    verification_ms += ms_since(tv);
  };
  if (confident) {
    r.message = text;
    verify(r);
    if (!r.valid) {
      confident = false;
      why_not = "; verification: " + r.verification.reason;
    }
  }
  if (!confident && fallback_) {
    // No hypothesis valid and verified: RANSAC, whose answer does not depend on yaw, in the network's axes, on the
    // whole voxelised clouds (more points than a sampling: a steadier answer).
    const auto t2 = SteadyClock::now();
    RegistrationResult f = mounted ? fallback_->register_pair(transformed(source, M), transformed(target, M))
                                   : fallback_->register_pair(source, target);
    f.T_target_source = to_scan(f.T_target_source);
    fallback_ms = ms_since(t2);
    f.message = std::string("no hypothesis was valid (") + text + why_not + "): " + fallback_->name() + " fallback" +
                (f.message.empty() ? std::string() : ": " + f.message);
    verify(f);  // the fallback is checked as any other estimate
    r = std::move(f);
  } else if (!confident) {
    if (r.valid) r.valid = false, r.declined = true;
    r.message = std::string(text) + why_not + "; no fallback method in this build";
  }
  for (const auto& [k, ms] : r.stage_times_ms) search.stages.emplace(k, ms);  // the fallback's own stages
  r.stage_times_ms = std::move(search.stages);
  r.timings = Timings{};
  r.timings.network_ms = search.network_ms;
  r.timings.fallback_ms = fallback_ms;
  r.timings.verification_ms = verification_ms;
  r.timings.method_ms = ms_since(t0);
  return r;
}

void add_robust_method(MethodRegistry& registry) {
  const bool has_ransac = registry.has("ransac");
  MethodFactory ransac = has_ransac ? registry.factory("ransac") : MethodFactory();
  registry.add("hdmnet_robust", "HDMNet (robust)", [ransac](MethodConfig& c) -> std::unique_ptr<RegistrationMethod> {
    RobustRegistrationOptions o;
    o.samplings = c.get_int("samplings", o.samplings);
    o.yaw_step_deg = c.get_double("yaw_step_deg", o.yaw_step_deg);
    o.accept_confidence = c.get_double("accept_confidence", o.accept_confidence);
    o.batch_size = static_cast<std::size_t>(std::max(1, c.get_int("batch_size", static_cast<int>(o.batch_size))));
    o.agree_rte_m = c.get_double("agree_rte_m", o.agree_rte_m);
    o.agree_rre_deg = c.get_double("agree_rre_deg", o.agree_rre_deg);
    o.seed = c.seed;
    VerificationOptions v;
    const bool verify = read_verification(c, v);
    auto network = std::make_unique<model::HDMNetRegistration>(model::registration_options(c));
    if (!network->trained()) std::fprintf(stderr, "hdmnet_robust: warning: %s\n", network->describe().c_str());
    return std::make_unique<RobustRegistration>(std::move(network), ransac ? ransac(c) : nullptr, o,
                                                verify ? std::optional<VerificationOptions>(v) : std::nullopt);
  });
}

}  // namespace hdmnet
