// The robust mode (include/hdmnet/methods/robust_registration.h).
#include "hdmnet/methods/robust_registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "hdmnet/core/error.h"
#include "hdmnet/core/metrics.h"
#include "hdmnet/core/random.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/core/transform.h"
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
  H.linear() = rotation_from_ypr(yaw_deg * M_PI / 180.0, 0, 0);
  return H;
}

struct Hypothesis {
  std::string label;
  Transform H = Transform::Identity();  ///< applied to the source before the network (identity: none)
};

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

PreprocessOptions RobustRegistration::preprocessing() const {
  PreprocessOptions p = network_->preprocessing();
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

  const std::size_t n = network_->preprocessing().num_points;
  const uint64_t seed = options_.seed ^ size_seed(source, target);
  // Target: one sampling; source: `samplings` of them (seeds as prepare_pair's: source s, target s + 1).
  const PointCloud target_n = random_sample(target, n, seed + 1);
  std::vector<PointCloud> sources;
  std::vector<Hypothesis> hypotheses;
  for (int k = 0; k < options_.samplings; ++k) {
    sources.push_back(random_sample(source, n, seed + 2 * static_cast<uint64_t>(k)));
    hypotheses.push_back({"sampling " + std::to_string(k + 1), Transform::Identity()});
  }
  std::vector<RegistrationResult> results = network_->register_sources(sources, target_n, options_.batch_size);
  std::size_t best = 0;
  auto pick_best = [&] {
    for (std::size_t i = 0; i < results.size(); ++i)
      if (results[i].confidence > results[best].confidence) best = i;
  };
  pick_best();
  std::map<std::string, double> stages{{"samplings", ms_since(t0)}};

  // The accept bar: the model's calibrated median confidence of good registrations; without one, the validity
  // threshold (then only the samplings' agreement decides whether to search).
  double accept = options_.accept_confidence;
  if (std::isnan(accept)) accept = network_->accept_confidence();
  if (std::isnan(accept)) accept = network_->min_confidence();
  // Do the samplings agree? A sure registration does not depend on the sampling, a wrong one usually does. The
  // most confident estimate needs one other sampling within agree_rte_m / agree_rre_deg (a majority of 3: one
  // sampling gone astray does not make the search necessary; all astray does).
  int agreeing = 0;
  double spread_m = 0, spread_deg = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const double dm = rte_m(results[i].T_target_source, results[best].T_target_source);
    const double dd = rre_deg(results[i].T_target_source, results[best].T_target_source);
    spread_m = std::max(spread_m, dm);
    spread_deg = std::max(spread_deg, dd);
    if (i != best && dm <= options_.agree_rte_m && dd <= options_.agree_rre_deg) ++agreeing;
  }
  const bool agree = options_.samplings == 1 || agreeing >= 1;
  char agreement[160];
  std::snprintf(agreement, sizeof agreement, "%d of the other %d samplings agree with it; all within %.2f m, %.2f deg",
                agreeing, options_.samplings - 1, spread_m, spread_deg);
  const bool sure = results[best].valid && results[best].confidence >= accept && agree;
  if (!sure && options_.yaw_step_deg > 0) {
    // Less sure than a typical good registration: perhaps a relative yaw beyond what the network was trained for.
    // The turns are about the vertical axis of the network's axes (z), mapped into the scans' axes.
    const auto t1 = SteadyClock::now();
    std::vector<PointCloud> turned;
    for (double yaw = options_.yaw_step_deg; yaw < 360 - 1e-9; yaw += options_.yaw_step_deg) {
      char label[48];
      std::snprintf(label, sizeof label, "yaw %+.0f deg", yaw > 180 ? yaw - 360 : yaw);
      hypotheses.push_back({label, to_scan(yaw_about_sensor(yaw))});
      turned.push_back(transformed(sources.front(), hypotheses.back().H));
    }
    std::vector<RegistrationResult> more = network_->register_sources(turned, target_n, options_.batch_size);
    for (RegistrationResult& r : more) results.push_back(std::move(r));
    pick_best();
    stages["yaw_hypotheses"] = ms_since(t1);
  }

  RegistrationResult r = results[best];
  // The network registered H * source: T_target_source = T' * H.
  r.T_target_source = r.T_target_source * hypotheses[best].H;
  char text[320];
  std::snprintf(text, sizeof text,
                "%s kept: the most confident of %zu hypotheses (confidence %.4g, accept bar %.4g; %s)",
                hypotheses[best].label.c_str(), results.size(), r.confidence, accept, agreement);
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
      verify_result(x, transformed(sources.front(), M), transformed(target_n, M), verification_);
      x.T_target_source = T_scan;
    } else {
      verify_result(x, sources.front(), target_n, verification_);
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
  for (const auto& [k, ms] : r.stage_times_ms) stages.emplace(k, ms);  // the fallback's own stages
  r.stage_times_ms = stages;
  r.timings = Timings{};
  r.timings.network_ms = stages["samplings"] + (stages.count("yaw_hypotheses") ? stages["yaw_hypotheses"] : 0.0);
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
