// HDMNet as a registration method: the C++ API for two in-memory clouds, and the RegistrationMethod that
// `hdmnet eval` and `hdmnet register` use.
#pragma once

#include <memory>
#include <string>

#include "hdmnet/core/registration.h"
#include "hdmnet/core/registration_details.h"
#include "hdmnet/model/checkpoint.h"

namespace hdmnet::model {

struct HDMNetRegistrationOptions {
  std::string model_path;  ///< checkpoint; empty = the shipped default if present, else random weights (said so)
  std::string device = "cpu";
  uint64_t seed = 0;  ///< sampling seed (and the random initialisation when there are no weights)
};

/// The default checkpoint shipped with the project, or empty when none is installed.
std::string default_model_path();

class HDMNetRegistration : public RegistrationMethod {
 public:
  explicit HDMNetRegistration(const HDMNetRegistrationOptions& options);
  std::string name() const override { return "hdmnet"; }
  PreprocessOptions preprocessing() const override;
  /// Clouds already voxelised and sampled to options().num_points (see preprocessing()).
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override;
  /// Raw scans: voxelise, sample, register (what a user with two scans calls).
  RegistrationResult register_scans(const PointCloud& source, const PointCloud& target);
  /// register_scans plus what the network saw and matched (its input, keypoints of layers 1-3, the coarse
  /// correspondences with their confidences), in the scans' coordinates: for pictures.
  RegistrationDetails register_scans_detailed(const PointCloud& source, const PointCloud& target);

  bool trained() const { return info_.trained(); }
  const CheckpointInfo& info() const { return info_; }
  /// "trained model <path>" or "RANDOM WEIGHTS (no trained model found): ..." for reports.
  std::string describe() const;

 private:
  /// register_pair's forward pass; fills `details` (keypoints, coarse matches) when given.
  RegistrationResult run(const PointCloud& source, const PointCloud& target, RegistrationDetails* details);
  /// Voxelise and sample both scans as register_scans does (target seed = source seed + 1).
  std::pair<PointCloud, PointCloud> prepare(const PointCloud& source, const PointCloud& target) const;

  HDMNetRegistrationOptions options_;
  CheckpointInfo info_;
  std::string source_;  ///< where the weights came from
  torch::Device device_;
  HDMNet net_{nullptr};
};

}  // namespace hdmnet::model
