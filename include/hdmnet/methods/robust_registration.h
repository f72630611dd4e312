// The robust mode (`hdmnet register --robust`, eval method hdmnet_robust, Python register(robust=True)): HDMNet tried
// on several hypotheses of the source, the most confident kept, and RANSAC when it is declined or fails verification.
//
//   1. `samplings` random samplings of the source (yaw 0), batched against one sampling of the target whose
//      features are computed once. Most pairs stop here: the most confident estimate is at least as confident as
//      a typical good registration (the model's calibrated accept_confidence, the median of the calibration
//      successes), and another sampling agrees with it (within agree_rte_m / agree_rre_deg: a sure registration
//      does not depend on the sampling; on real pairs with the source turned by 30 deg, wrong estimates just above
//      the accept bar were kept without this check).
//   2. Otherwise the source turned about the sensor's vertical axis (z through the origin) by every `yaw_step_deg`
//      (30, 60, ..., 330 deg): the network is trained for relative yaws of about +-20 deg, so a grid of 30 deg leaves
//      every true yaw within 15 deg of a hypothesis. The most confident of all hypotheses is kept. (Searching only when
//      every sampling is declined is not enough: with the source turned by 90 deg, wrong estimates came out just
//      above the validity threshold, the right yaw hypothesis 4-7x above it.)
//   3. The one kept is verified (include/hdmnet/methods/verification.h). When the network declined it or it fails
//      the verification, the fallback method (RANSAC on FPFH, which does not depend on yaw) registers the whole
//      voxelised clouds, its estimate is verified too, and the message says so. A fallback estimate that fails is
//      declined.
// The hypotheses are scored by the network's confidence only: it is what both thresholds are calibrated on. Apart
// from the network's own forward pass (which applies the sensor's mounting itself), the turns, the fallback and the
// verification work in the network's axes, so that the same scans give the same answer in any mounting.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "hdmnet/methods/verification.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/registration/method_registry.h"

namespace hdmnet {

struct RobustRegistrationOptions {
  int samplings = 3;         ///< source samplings tried first, at yaw 0 (>= 1)
  double yaw_step_deg = 30;  ///< spacing of the yaw hypotheses tried below accept_confidence; 0 = none
  /// A sampling at least this confident (and agreeing with the others) is kept without yaw hypotheses. NaN: the
  /// model's calibrated value; when the model has none, its validity threshold.
  double accept_confidence = std::numeric_limits<double>::quiet_NaN();
  /// Another sampling agrees with the most confident one when its estimate is within these of it: half the success
  /// criteria (2 m, 5 deg), several times the spread of good registrations (~0.1 m, ~0.5 deg on real pairs).
  double agree_rte_m = 1.0;
  double agree_rre_deg = 2.0;
  std::size_t batch_size = 4;  ///< sources per batched forward pass
  uint64_t seed = 0;           ///< mixed with the clouds' sizes, so that each pair has its own fixed samplings
};

class RobustRegistration : public RegistrationMethod {
 public:
  /// `fallback` may be null (a build without the classical methods): then a pair with no valid, verified
  /// hypothesis returns the most confident one, declined.
  /// `verification`: the check of the hypothesis kept and of the fallback's estimate; none without it.
  RobustRegistration(std::unique_ptr<model::HDMNetRegistration> network, std::unique_ptr<RegistrationMethod> fallback,
                     const RobustRegistrationOptions& options = {},
                     std::optional<VerificationOptions> verification = std::nullopt);

  std::string name() const override { return "hdmnet_robust"; }
  std::string variant() const override { return network_->variant(); }
  std::string check_scan(const PointCloud& raw_scan) const override { return network_->check_scan(raw_scan); }
  /// The network's voxel size without sampling: the method draws its own samplings of the voxelised clouds.
  geometry::PreprocessOptions preprocessing() const override;
  /// Voxelised clouds (prepare_pair with preprocessing()). timings: network (samplings and yaw hypotheses),
  /// fallback, verification; stage_times_ms: "samplings", "yaw_hypotheses" (when they ran) and the fallback's
  /// stages; `message` names the hypothesis kept, or the fallback and why.
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override;

  const model::HDMNetRegistration& network() const { return *network_; }

 private:
  std::unique_ptr<model::HDMNetRegistration> network_;
  std::unique_ptr<RegistrationMethod> fallback_;
  RobustRegistrationOptions options_;
  bool verify_;
  VerificationOptions verification_;
};

/// Adds "hdmnet_robust": the "hdmnet" method's options (model, device, min_confidence) plus samplings,
/// yaw_step_deg, accept_confidence, agree_rte_m, agree_rre_deg, batch_size and the verification's (verify,
/// verify_min_overlap, ...: read_verification); the fallback is the registry's "ransac" when it has one, built from
/// the same config.
void add_robust_method(MethodRegistry& registry);

}  // namespace hdmnet
