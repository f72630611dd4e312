#include "hdmnet/classical/methods.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/FastGlobalRegistration.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Random.h>

#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "open3d_util.h"

namespace hdmnet {

namespace o3r = open3d::pipelines::registration;
using namespace classical_detail;

namespace {

using Clock = SteadyClock;

void check_common(const ClassicalCommonOptions& c) {
  if (c.num_threads < 0) throw Error("num_threads must be >= 0, got " + std::to_string(c.num_threads));
}

Transform checked_transform(const Eigen::Matrix4d& M) {
  Transform T;
  T.matrix() = M;
  return geometry::orthonormalized(T);
}

class IdentityMethod final : public RegistrationMethod {
 public:
  explicit IdentityMethod(const ClassicalCommonOptions& c) : common_(c) { check_common(c); }
  std::string name() const override { return "identity"; }
  geometry::PreprocessOptions preprocessing() const override { return common_.preprocess; }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    const auto t0 = Clock::now();
    if (source.empty() || target.empty()) throw Error("identity: empty input cloud");
    RegistrationResult r;
    r.T_target_source = Transform::Identity();
    r.confidence = std::numeric_limits<double>::quiet_NaN();  // no notion of confidence
    r.valid = true;
    r.message = "sanity row: the identity as the estimate";
    r.timings.method_ms = ms_between(t0, Clock::now());
    return r;
  }

 private:
  ClassicalCommonOptions common_;
};

class IcpMethod final : public RegistrationMethod {
 public:
  IcpMethod(const ClassicalCommonOptions& c, const IcpMethodOptions& o, bool plane)
      : common_(c), options_(o), plane_(plane) {
    check_common(c);
    options_.icp.num_threads = c.num_threads;
  }
  std::string name() const override { return plane_ ? "icp_p2pl" : "icp_p2p"; }
  geometry::PreprocessOptions preprocessing() const override { return common_.preprocess; }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    // From the identity, as in the paper's Table 1.
    return plane_ ? icp_point_to_plane(source, target, Transform::Identity(), options_.icp)
                  : icp_point_to_point(source, target, Transform::Identity(), options_.icp);
  }

 private:
  ClassicalCommonOptions common_;
  IcpMethodOptions options_;
  bool plane_;
};

void check_fgr(const FgrMethodOptions& o) {
  check_positive(o.max_correspondence_distance_m, "FGR max_correspondence_distance_m");
  check_positive(o.fitness_distance_m, "FGR fitness_distance_m");
  if (o.iterations <= 0) throw Error("FGR iterations must be positive, got " + std::to_string(o.iterations));
  if (!(o.division_factor > 1.0))
    throw Error("FGR division_factor must be > 1, got " + std::to_string(o.division_factor));
  if (!(o.tuple_scale > 0 && o.tuple_scale < 1)) throw Error("FGR tuple_scale must be in (0, 1)");
  if (o.max_tuple_count <= 0) throw Error("FGR max_tuple_count must be positive");
}

// Both clouds in Open3D with their FPFH descriptors (normals estimated inside): what FGR and RANSAC start from.
struct FeatureClouds {
  std::shared_ptr<open3d::geometry::PointCloud> source, target;
  std::shared_ptr<open3d::pipelines::registration::Feature> source_features, target_features;
};

FeatureClouds feature_clouds(const PointCloud& source, const PointCloud& target, const FpfhOptions& options,
                             const std::string& method) {
  FeatureClouds f;
  f.source = to_open3d(source, method + " source cloud");
  f.target = to_open3d(target, method + " target cloud");
  f.source_features = fpfh(*f.source, options);
  f.target_features = fpfh(*f.target, options);
  return f;
}

class FgrMethod final : public RegistrationMethod {
 public:
  FgrMethod(const ClassicalCommonOptions& c, const FgrMethodOptions& o) : common_(c), options_(o) {
    check_common(c);
    check_fgr(o);
  }
  std::string name() const override { return "fgr"; }
  geometry::PreprocessOptions preprocessing() const override { return common_.preprocess; }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    const auto t0 = Clock::now();
    const ScopedOpenMPThreads threads(common_.num_threads);
    const auto [src, tgt, fs, ft] = feature_clouds(source, target, options_.features, "FGR");
    const auto t1 = Clock::now();
    // FGR samples tuples with Open3D's global generator: seed it from the pair so that results do not depend on
    // the order of pairs (single-threaded runs are then reproducible), and take turns with other threads' calls.
    const auto turn = open3d_random_turn();
    open3d::utility::random::Seed(content_seed(source, target, 0));
    const o3r::FastGlobalRegistrationOption fgr(options_.division_factor, /*use_absolute_scale=*/true,
                                                /*decrease_mu=*/true, options_.max_correspondence_distance_m,
                                                options_.iterations, options_.tuple_scale, options_.max_tuple_count,
                                                options_.tuple_test);
    const o3r::RegistrationResult r = o3r::FastGlobalRegistrationBasedOnFeatureMatching(*src, *tgt, *fs, *ft, fgr);
    const auto t2 = Clock::now();
    RegistrationResult out;
    // Open3D returns exactly the identity when too few correspondences survive its tuple test.
    if (!r.transformation_.allFinite() || r.transformation_.isIdentity(0.0)) {
      out.valid = false;
      out.message = "FGR found too few tuple-consistent FPFH correspondences";
    } else {
      out.T_target_source = checked_transform(r.transformation_);
      const o3r::RegistrationResult e =
          o3r::EvaluateRegistration(*src, *tgt, options_.fitness_distance_m, out.T_target_source.matrix());
      out.confidence = e.fitness_;
      out.inliers = e.correspondence_set_.size();
      out.valid = true;
    }
    const auto t3 = Clock::now();
    out.stage_times_ms = {
        {"features", ms_between(t0, t1)}, {"fgr", ms_between(t1, t2)}, {"fitness", ms_between(t2, t3)}};
    out.timings.method_ms = ms_between(t0, t3);
    return out;
  }

 private:
  ClassicalCommonOptions common_;
  FgrMethodOptions options_;
};

void check_ransac(const RansacMethodOptions& o) {
  check_positive(o.max_correspondence_distance_m, "RANSAC max_correspondence_distance_m");
  if (o.ransac_n < 3) throw Error("RANSAC ransac_n must be at least 3, got " + std::to_string(o.ransac_n));
  if (o.max_iterations <= 0)
    throw Error("RANSAC max_iterations must be positive, got " + std::to_string(o.max_iterations));
  if (!(o.confidence > 0 && o.confidence < 1))
    throw Error("RANSAC confidence must be in (0, 1), got " + std::to_string(o.confidence));
  if (!(o.edge_length_ratio > 0 && o.edge_length_ratio < 1))
    throw Error("RANSAC edge_length_ratio must be in (0, 1), got " + std::to_string(o.edge_length_ratio));
}

class RansacMethod final : public RegistrationMethod {
 public:
  RansacMethod(const ClassicalCommonOptions& c, const RansacMethodOptions& o) : common_(c), options_(o) {
    check_common(c);
    check_ransac(o);
    options_.features.num_threads = options_.matching.num_threads = 0;  // ScopedOpenMPThreads below decides
  }
  std::string name() const override { return "ransac"; }
  geometry::PreprocessOptions preprocessing() const override { return common_.preprocess; }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override {
    const auto t0 = Clock::now();
    const ScopedOpenMPThreads threads(common_.num_threads);
    const auto [src, tgt, fs, ft] = feature_clouds(source, target, options_.features, "RANSAC");
    const auto t1 = Clock::now();
    const std::vector<FeatureMatch> matches = match_features(fs->data_, ft->data_, options_.matching);
    o3r::CorrespondenceSet corres;
    corres.reserve(matches.size());
    for (const auto& m : matches) corres.emplace_back(static_cast<int>(m.source), static_cast<int>(m.target));
    const auto t2 = Clock::now();

    RegistrationResult out;
    if (corres.size() < static_cast<std::size_t>(options_.ransac_n)) {
      out.valid = false;
      out.message = "RANSAC: only " + std::to_string(corres.size()) + " feature matches";
    } else {
      // Seeded per pair (see FgrMethod). Open3D runs hypotheses on OpenMP threads, so only single-threaded runs
      // are bit-reproducible.
      const auto turn = open3d_random_turn();
      open3d::utility::random::Seed(content_seed(source, target, options_.seed));
      const o3r::CorrespondenceCheckerBasedOnEdgeLength edge(options_.edge_length_ratio);
      const o3r::CorrespondenceCheckerBasedOnDistance distance(options_.max_correspondence_distance_m);
      const o3r::RegistrationResult r = o3r::RegistrationRANSACBasedOnCorrespondence(
          *src, *tgt, corres, options_.max_correspondence_distance_m, o3r::TransformationEstimationPointToPoint(false),
          options_.ransac_n, {edge, distance},
          o3r::RANSACConvergenceCriteria(options_.max_iterations, options_.confidence));
      if (r.correspondence_set_.empty() || !r.transformation_.allFinite()) {
        out.valid = false;
        out.message = "RANSAC found no hypothesis passing the checks (" + std::to_string(corres.size()) + " matches)";
      } else {
        out.T_target_source = checked_transform(r.transformation_);
        out.confidence = r.fitness_;
        out.inliers = r.correspondence_set_.size();
        out.valid = true;
        out.message = std::to_string(corres.size()) + " matches";
      }
    }
    const auto t3 = Clock::now();
    out.stage_times_ms = {
        {"features", ms_between(t0, t1)}, {"matching", ms_between(t1, t2)}, {"ransac", ms_between(t2, t3)}};
    out.timings.method_ms = ms_between(t0, t3);
    return out;
  }

 private:
  ClassicalCommonOptions common_;
  RansacMethodOptions options_;
};

}  // namespace

std::unique_ptr<RegistrationMethod> make_identity_method(const ClassicalCommonOptions& c) {
  return std::make_unique<IdentityMethod>(c);
}
std::unique_ptr<RegistrationMethod> make_icp_p2p_method(const ClassicalCommonOptions& c, const IcpMethodOptions& o) {
  return std::make_unique<IcpMethod>(c, o, false);
}
std::unique_ptr<RegistrationMethod> make_icp_p2pl_method(const ClassicalCommonOptions& c, const IcpMethodOptions& o) {
  return std::make_unique<IcpMethod>(c, o, true);
}
std::unique_ptr<RegistrationMethod> make_fgr_method(const ClassicalCommonOptions& c, const FgrMethodOptions& o) {
  return std::make_unique<FgrMethod>(c, o);
}
std::unique_ptr<RegistrationMethod> make_ransac_method(const ClassicalCommonOptions& c, const RansacMethodOptions& o) {
  return std::make_unique<RansacMethod>(c, o);
}

}  // namespace hdmnet
