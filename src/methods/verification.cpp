// The check after every estimate (include/hdmnet/methods/verification.h).
#include "hdmnet/methods/verification.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <unordered_map>

#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/geometry/knn.h"
#include "hdmnet/geometry/plane_fit.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/model/hdmnet_registration.h"

namespace hdmnet {

namespace {

// The tests' neighbour searches: the target's tree and the source subset, moved by candidate estimates.
class OverlapProbe {
 public:
  OverlapProbe(const PointCloud& target, std::vector<Eigen::Vector3f> source, const VerificationOptions& o)
      : target_(target.xyz),
        tree_(target.xyz),
        source_(std::move(source)),
        options_(o),
        d2_(static_cast<float>(o.inlier_distance_m * o.inlier_distance_m)) {}

  /// The share of the first `count` points of the source subset (all: 0) with a target point within the inlier
  /// distance under T; the inliers' target indices in `matched` when given.
  double overlap(const Transform& T, std::vector<uint32_t>* matched = nullptr, std::size_t count = 0) {
    moved_.resize(count == 0 ? source_.size() : std::min(count, source_.size()));
    const Eigen::Matrix3f R = T.linear().cast<float>();
    const Eigen::Vector3f t = T.translation().cast<float>();
    for (std::size_t i = 0; i < moved_.size(); ++i) moved_[i] = R * source_[i] + t;
    tree_.knn_batch(moved_, 1, indices_, sq_, options_.num_threads);
    std::size_t inliers = 0;
    for (std::size_t i = 0; i < moved_.size(); ++i) {
      if (sq_[i] > d2_) continue;
      ++inliers;
      if (matched) matched->push_back(indices_[i]);
    }
    return static_cast<double>(inliers) / static_cast<double>(moved_.size());
  }

  /// The target's surface normal at point j: the least-variance direction of its nearest neighbours.
  Eigen::Vector3d normal_at(uint32_t j) const {
    const geometry::Neighbors nb = tree_.knn(target_[j], static_cast<std::size_t>(options_.normal_neighbors));
    return geometry::fit_plane(target_, nb.indices).normal;
  }

 private:
  const std::vector<Eigen::Vector3f>& target_;
  geometry::KdTree tree_;
  std::vector<Eigen::Vector3f> source_, moved_;
  const VerificationOptions& options_;
  float d2_;
  std::vector<uint32_t> indices_;
  std::vector<float> sq_;
};

std::string direction_text(const Eigen::Vector3d& v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", v.x(), v.y(), v.z());
  return buf;
}

}  // namespace

VerificationOptions VerificationOptions::calibrated() {
  // `hdmnet verification` on 2,960 estimates of the shipped model with its 3 fine passes (hdmnet and hdmnet_icp_fast,
  // measured with verify=measure) on simulated validation pairs: sequences 06-07 and the rural 14 (seed 101), 32-beam
  // 06-07 (seed 103), and the source turned by 30 to 180 deg; the tests decline at most 2% of the successes the
  // network kept valid (docs/guide/registering.md "The verification", experiments/verification/run.sh; the records
  // are runs/verification/calibration, and test EvalCli.VerificationReproducesTheShippedThresholds holds the two
  // together). The turn test catches no failure there that the others miss, so it keeps its neutral +inf.
  VerificationOptions o;
  o.min_overlap = 0.5718;
  o.max_slip_ratio = 1.0864;
  o.max_turn_ratio = std::numeric_limits<double>::infinity();
  o.min_constraint = 0.0130;
  return o;
}

namespace {

// The weakest eigenvalue and eigenvector of the translation block of the point-to-plane normal matrix, per inlier
// (the target normals at the matched points): how well the scans pin the translation down, and where least.
void measure_constraint(OverlapProbe& probe, const std::vector<uint32_t>& matched, Verification& v) {
  v.constraint = 0;
  if (matched.empty()) return;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  std::unordered_map<uint32_t, Eigen::Vector3d> normals;
  for (uint32_t j : matched) {
    auto it = normals.find(j);
    if (it == normals.end()) it = normals.emplace(j, probe.normal_at(j)).first;
    A += it->second * it->second.transpose();
  }
  A /= static_cast<double>(matched.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  v.constraint = std::max(0.0, eig.eigenvalues()(0));
  v.weakest_direction = eig.eigenvectors().col(0);
  Eigen::Index k = 0;
  v.weakest_direction.cwiseAbs().maxCoeff(&k);
  if (v.weakest_direction(k) < 0) v.weakest_direction = -v.weakest_direction;  // one sign, for messages
}

// The alternatives: shifts along the weakest direction and turns about the source's sensor. Each is scored on a
// coarse subset first (kCoarse points, a ratio within a few percent), the best of each kind again on all.
void measure_alternatives(OverlapProbe& probe, const Transform& T, bool matched, const VerificationOptions& o,
                          Verification& v) {
  constexpr std::size_t kCoarse = 512;
  const double base = std::max(v.overlap, 1e-9);
  auto best_of = [&](const std::vector<std::pair<double, Transform>>& alternatives, double& ratio, double& at) {
    ratio = 0;
    std::size_t best = alternatives.size();
    double best_coarse = -1;
    for (std::size_t i = 0; i < alternatives.size(); ++i) {
      const double r = probe.overlap(alternatives[i].second, nullptr, kCoarse);
      if (r > best_coarse) best_coarse = r, best = i;
    }
    if (best == alternatives.size()) return;
    ratio = probe.overlap(alternatives[best].second) / base;
    at = alternatives[best].first;
  };
  std::vector<std::pair<double, Transform>> shifts, turns;
  if (matched)
    for (double s = o.slip_min_m; s <= o.slip_range_m + 1e-9; s += o.slip_step_m)
      for (double sign : {-1.0, 1.0}) {
        Transform S = Transform::Identity();
        S.translation() = sign * s * v.weakest_direction;
        shifts.emplace_back(sign * s, S * T);
      }
  if (o.turn_step_deg > 0)
    for (double deg = o.turn_step_deg; deg < 360 - 1e-9; deg += o.turn_step_deg) {
      Transform R = Transform::Identity();
      R.linear() = geometry::rotation_from_ypr(deg * M_PI / 180.0, 0, 0);  // about the source sensor's z axis
      turns.emplace_back(deg > 180 ? deg - 360 : deg, T * R);
    }
  best_of(shifts, v.slip_ratio, v.slip_m);
  best_of(turns, v.turn_ratio, v.turn_deg);
}

// The first test the measurements fail, in words; empty when they pass.
std::string decline_reason(const Verification& v, const VerificationOptions& o) {
  char buf[240];
  if (v.overlap < o.min_overlap) {
    std::snprintf(buf, sizeof buf, "the scans overlap by %.2f under it, below %.2f", v.overlap, o.min_overlap);
  } else if (v.constraint < o.min_constraint) {
    std::snprintf(buf, sizeof buf, "the translation along %s is unconstrained (%.4f, below %.4f)",
                  direction_text(v.weakest_direction).c_str(), v.constraint, o.min_constraint);
  } else if (v.slip_ratio >= o.max_slip_ratio) {
    std::snprintf(buf, sizeof buf,
                  "shifted by %+.1f m along %s it fits as well (overlap ratio %.2f): the translation "
                  "along it is ambiguous",
                  v.slip_m, direction_text(v.weakest_direction).c_str(), v.slip_ratio);
  } else if (v.turn_ratio >= o.max_turn_ratio) {
    std::snprintf(buf, sizeof buf,
                  "turned by %+.0f deg it fits nearly as well (overlap ratio %.2f): the yaw is ambiguous", v.turn_deg,
                  v.turn_ratio);
  } else {
    buf[0] = '\0';
  }
  return buf;
}

}  // namespace

Verification verify_registration(const PointCloud& source, const PointCloud& target, const Transform& T,
                                 const VerificationOptions& o) {
  if (source.empty() || target.empty()) throw Error("verification: an empty cloud");
  if (!(o.inlier_distance_m > 0) || o.normal_neighbors < 3 || !(o.slip_step_m > 0) || o.source_points == 0)
    throw Error(
        "verification: inlier_distance_m and slip_step_m must be > 0, normal_neighbors >= 3, "
        "source_points >= 1");
  Verification v;
  v.measured = true;
  std::vector<Eigen::Vector3f> subset;
  for (std::size_t i : geometry::random_sample_indices(source.size(), std::min(o.source_points, source.size()), o.seed))
    subset.push_back(source.xyz[i]);
  OverlapProbe probe(target, std::move(subset), o);
  std::vector<uint32_t> matched;
  v.overlap = probe.overlap(T, &matched);
  measure_constraint(probe, matched, v);
  measure_alternatives(probe, T, !matched.empty(), o, v);
  v.reason = decline_reason(v, o);
  return v;
}

void verify_result(RegistrationResult& r, const PointCloud& source, const PointCloud& target,
                   const VerificationOptions& options) {
  if (!r.valid && !r.declined) return;  // no estimate
  const auto t0 = SteadyClock::now();
  r.verification = verify_registration(source, target, r.T_target_source, options);
  r.timings.verification_ms += ms_since(t0);
  if (r.valid && !r.verification.reason.empty()) {
    r.valid = false;
    r.declined = true;
    r.message = "verification: " + r.verification.reason + (r.message.empty() ? "" : " (" + r.message + ")");
  }
}

VerificationOptions VerificationOptions::for_model(const std::string& model_path) {
  const auto t = model::model_metadata_numbers(model_path, model::kVerificationMetadataKey);
  if (t.empty()) return calibrated();
  VerificationOptions o;  // a threshold the model leaves out declines nothing
  for (const VerificationThreshold& th : kVerificationThresholds)
    if (const auto it = t.find(th.name); it != t.end()) o.*th.value = it->second;
  return o;
}

bool read_verification(MethodConfig& c, VerificationOptions& o) {
  const std::string mode = c.get_string("verify", "on");
  if (mode != "on" && mode != "measure" && mode != "off")
    throw Error("method option 'verify' must be on, measure or off, got '" + mode + "'");
  o = mode == "on" ? VerificationOptions::for_model(c.get_string("model", "")) : VerificationOptions();
  for (const VerificationThreshold& th : kVerificationThresholds)
    o.*th.value = c.get_double(std::string("verify_") + th.name, o.*th.value);
  o.seed = c.seed;
  o.num_threads = c.num_threads;
  return mode != "off";
}

namespace {

class VerifiedMethod : public RegistrationMethod {
 public:
  VerifiedMethod(std::unique_ptr<RegistrationMethod> method, const VerificationOptions& o)
      : method_(std::move(method)), options_(o) {
    if (!method_) throw Error("verification: no method");
  }
  std::string name() const override { return method_->name(); }
  std::string variant() const override { return method_->variant(); }
  std::string check_scan(const PointCloud& raw_scan) const override { return method_->check_scan(raw_scan); }
  geometry::PreprocessOptions preprocessing() const override { return method_->preprocessing(); }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    const auto t0 = SteadyClock::now();
    RegistrationResult r = method_->register_pair(source, target);
    verify_result(r, source, target, options_);
    r.timings.method_ms = ms_since(t0);
    return r;
  }

 private:
  std::unique_ptr<RegistrationMethod> method_;
  VerificationOptions options_;
};

}  // namespace

std::unique_ptr<RegistrationMethod> make_verified_method(std::unique_ptr<RegistrationMethod> method,
                                                         const VerificationOptions& options) {
  return std::make_unique<VerifiedMethod>(std::move(method), options);
}

}  // namespace hdmnet
