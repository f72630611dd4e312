// The one interface every registration method implements (identity, ICP, FGR, RANSAC, HDMNet), and the one result
// type they return, so that the evaluator, the CLI and the benchmarks treat them alike.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet {

/// How well two scans agree under an estimate, measured after the method and independent of it
/// (include/hdmnet/methods/verification.h). NaN where it was not measured.
struct Verification {
  static constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();
  bool measured = false;
  /// The share of source points with a target point within the inlier distance.
  double overlap = kNotMeasured;
  /// The smallest eigenvalue of the point-to-plane problem's translation block (sum of n n^T over the inliers'
  /// target normals, per inlier: 1/3 when every direction is constrained alike, 0 when one is not at all), and its
  /// eigenvector, in the target's axes.
  double constraint = kNotMeasured;
  Eigen::Vector3d weakest_direction = Eigen::Vector3d::Zero();
  /// The best overlap with the estimate shifted along the weakest direction (by 2 m or more), relative to
  /// `overlap`, and that shift in metres: >= 1 means a shifted estimate fits as well (an along-track slip).
  double slip_ratio = kNotMeasured;
  double slip_m = kNotMeasured;
  /// The best overlap with the source turned about its sensor's vertical axis (every turn step but 0), relative
  /// to `overlap`, and that turn in degrees.
  double turn_ratio = kNotMeasured;
  double turn_deg = kNotMeasured;
  std::string reason;  ///< why the estimate fails verification; empty when it passes (or was not measured)
};

/// Where a registration's time went, in milliseconds: typed, so that a front end reads its stages by field. A
/// method fills the stages it has and leaves 0 where it has none.
struct Timings {
  double preprocess_ms = 0;    ///< voxelising and sampling both scans (register_scans; 0 from register_pair)
  double network_ms = 0;       ///< the network's forward passes (every sampling and yaw hypothesis of the robust mode)
  double refinement_ms = 0;    ///< ICP after the estimate (hdmnet_icp, hdmnet_icp_fast)
  double fallback_ms = 0;      ///< the robust mode's RANSAC, when it kept no hypothesis
  double verification_ms = 0;  ///< the check after the estimate
  double method_ms = 0;        ///< everything inside register_pair: the stages above but preprocess_ms, and the rest
  double end_to_end_ms = 0;    ///< preprocess_ms + method_ms (register_scans; 0 from register_pair)
};

struct RegistrationResult {
  Transform T_target_source = Transform::Identity();
  /// Method-specific confidence in [0, 1] where the method has one (ICP: fitness; RANSAC: inlier ratio; HDMNet:
  /// mean layer-1 correspondence confidence); NaN when it has none.
  double confidence = 0.0;
  bool valid = false;  ///< false when the method failed or declined its estimate; `message` says why
  /// valid is false, yet T_target_source is the method's estimate, which it declined as untrustworthy (HDMNet: its
  /// confidence is below the model's calibrated threshold). False whenever valid is true.
  bool declined = false;
  std::string message;      ///< why it is not valid, or notes
  std::size_t inliers = 0;  ///< correspondences supporting the estimate, where the method counts them
  Timings timings;
  /// A method's finer stages beyond `timings`, for profiling (FPFH "features", ICP per distance "icp_1.00m", the
  /// robust mode's "samplings" and "yaw_hypotheses", ...); names differ between methods.
  std::map<std::string, double> stage_times_ms;
  Verification verification;  ///< the check after the estimate, where the method ran one
  /// About the input, whatever the result (register_scans: RegistrationMethod::check_scan, e.g. scans of another
  /// sensor than the model's); empty when there is nothing to say.
  std::string warning;

  /// Why the result is not valid (the method declined its estimate or failed); empty when it is valid.
  std::string reason() const { return valid ? std::string() : message; }
  /// The method's notes on a valid result (which hypothesis the robust mode kept, say); empty otherwise.
  std::string note() const { return valid ? message : std::string(); }
};

/// The timings by name (preprocess, network, refine, fallback, verification, method, end_to_end), in that order, as
/// the front ends report them (`hdmnet register --json`, Python's Result.timings_ms).
std::vector<std::pair<std::string, double>> timing_values(const Timings& t);

/// The verification's scalar measurements by name (overlap, constraint, slip_ratio, slip_m, turn_ratio,
/// turn_deg), in that order, as front ends print them; empty when it was not measured.
std::vector<std::pair<std::string, double>> verification_values(const Verification& v);

class RegistrationMethod {
 public:
  virtual ~RegistrationMethod() = default;
  /// Short stable name used by --methods and in reports: "icp_p2p", "hdmnet", ...
  virtual std::string name() const = 0;
  /// What sets this instance apart from the method its name stands for, for tables and legends; empty when
  /// nothing does. A network reports an architecture other than its default (an ablation, HRegNet's coarse layer),
  /// so that a table labelled "HDMNet" holds HDMNet.
  virtual std::string variant() const { return ""; }
  /// How the harness prepares this method's input from a raw scan (voxel size, sample count). The time of this
  /// step counts in the end-to-end time, not in timings.method_ms.
  virtual geometry::PreprocessOptions preprocessing() const = 0;
  /// Estimates T_target_source from two preprocessed clouds. Throws hdmnet::Error on invalid input. Every method of
  /// this project may be called from several threads at once, on one instance: register_pair changes no state of
  /// the method and no process-wide setting.
  virtual RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) = 0;
  /// What the method has to say about a raw scan before it registers it, empty when nothing: a network made for one
  /// sensor says when the scan shows another's beams. Safe from any thread, as register_pair.
  virtual std::string check_scan(const PointCloud& /*raw_scan*/) const { return {}; }
};

/// The one call to register two raw scans: prepares them as `method` expects (prepare_pair with its
/// preprocessing(): voxel grid, sampling, the degenerate-cloud check) and registers them, with
/// timings.preprocess_ms (the check_scan of the source included) and timings.end_to_end_ms filled, and `warning`
/// set from method.check_scan(source). Throws Error when a scan cannot be registered (the message
/// starts with "source" or "target" for a degenerate one) or the method throws. Safe from any thread, as
/// register_pair.
RegistrationResult register_scans(RegistrationMethod& method, const PointCloud& source, const PointCloud& target);

}  // namespace hdmnet
