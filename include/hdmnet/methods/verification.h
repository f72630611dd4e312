// The check after every estimate (network, refined, robust, fallback): do the two scans agree under it, and could
// another estimate near it explain them as well? It looks only at the clouds and the estimate, never at how the
// estimate was made, so that one calibration holds for every method.
//
//   overlap     the share of source points with a target point within inlier_distance_m. A wrong yaw or a
//               translation off by metres leaves much of the scene unmatched.
//   constraint  the weakest direction of the point-to-plane problem at the estimate: the smallest eigenvalue of
//               sum n n^T over the inliers' target normals (the translation block of the 6x6 normal matrix, as in
//               LOAM's degeneracy factor). On a straight road ground and walls leave the along-track translation
//               weakly held.
//   slip        the overlap with the estimate shifted along that weakest direction by 2 to slip_range_m metres.
//               Where a shifted estimate fits as well, the scans cannot tell the two apart: the slips of the network
//               along straight roads are of this kind.
//   turn        the overlap with the source turned about its sensor's vertical axis by every turn_step_deg. Where
//               a turned estimate fits as well, the yaw is ambiguous.
// An estimate passes when overlap >= min_overlap, constraint >= min_constraint, slip_ratio < max_slip_ratio and
// turn_ratio < max_turn_ratio; otherwise `reason` names the first test it fails. The thresholds were calibrated on
// simulated validation pairs (docs/guide/registering.md "The verification"): those of calibrated() for the shipped
// model, and a model's own where `hdmnet calibrate --verification` stored them with it (for_model).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "hdmnet/registration/method_registry.h"
#include "hdmnet/registration/registration.h"
#include "hdmnet/registration/verification_thresholds.h"

namespace hdmnet {

/// The measurement's settings; the thresholds (the base) default to declining nothing.
struct VerificationOptions : VerificationThresholds {
  std::size_t source_points = 2048;  ///< source points the tests use (a fixed random subset)
  double inlier_distance_m = 0.6;    ///< a source point is an inlier with a target point this near
  int normal_neighbors = 10;         ///< target normals from this many nearest target points
  /// Shifts tried along the weakest direction: +-[slip_min_m, slip_range_m] metres, slip_step_m apart (a shift
  /// below 2 m is within the benchmark's success criterion: no slip to detect).
  double slip_min_m = 2;
  double slip_range_m = 12;
  double slip_step_m = 0.5;
  double turn_step_deg = 30;  ///< turns tried about the source sensor's vertical axis; 0 = none
  uint64_t seed = 0;          ///< of the source subset
  int num_threads = 1;        ///< threads of the neighbour searches
  /// The thresholds calibrated for the shipped model's input (voxel 0.3 m, 16384 points).
  static VerificationOptions calibrated();
  /// The thresholds calibrated for the model at `model_path` (its metadata "verification", written by `hdmnet
  /// calibrate --verification`); calibrated() for a model without them and for an empty path. Throws FileError
  /// naming an unreadable checkpoint.
  static VerificationOptions for_model(const std::string& model_path);
};

/// Measures `T_target_source` on the two clouds (as the method took them) and decides whether it passes.
/// Throws Error on an empty cloud.
Verification verify_registration(const PointCloud& source, const PointCloud& target, const Transform& T_target_source,
                                 const VerificationOptions& options);

/// Verifies `result` (when it holds an estimate: valid or declined) and declines a valid one that fails, with the
/// reason in its message. Its time is added to timings.verification_ms.
void verify_result(RegistrationResult& result, const PointCloud& source, const PointCloud& target,
                   const VerificationOptions& options);

/// The verification options of a method's config: verify = on (the thresholds of the config's model:
/// for_model(model)), measure (measured,
/// nothing declined) or off; verify_min_overlap, verify_min_constraint, verify_max_slip_ratio and
/// verify_max_turn_ratio override a threshold. Returns false for off.
bool read_verification(MethodConfig& config, VerificationOptions& options);

/// `method` with verify_result after each estimate; name, variant and preprocessing are the method's.
std::unique_ptr<RegistrationMethod> make_verified_method(std::unique_ptr<RegistrationMethod> method,
                                                         const VerificationOptions& options);

}  // namespace hdmnet
