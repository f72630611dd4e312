// HDMNet as a registration method: the C++ API for two in-memory clouds, and the RegistrationMethod that
// `hdmnet eval` and `hdmnet register` use. Free of LibTorch's headers (the network lives behind a pimpl), so that
// a program that registers scans compiles without them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "hdmnet/core/registration.h"
#include "hdmnet/core/registration_details.h"

namespace hdmnet::model {

struct HDMNetRegistrationOptions {
  /// Checkpoint. Empty: random weights seeded by `seed`, and describe() says so (front ends resolve the shipped
  /// model themselves: find_shipped_model).
  std::string model_path;
  std::string device = "cpu";
  uint64_t seed = 0;    ///< sampling seed (and the random initialisation when there are no weights)
  int num_threads = 0;  ///< LibTorch threads during each call (restored after); 0 = leave LibTorch's setting
};

/// The shipped model's file name, models/hdmnet_kitti.pt in a checkout and share/hdmnet/models/ when installed.
inline constexpr const char* kShippedModelName = "hdmnet_kitti.pt";
/// The first of `dirs` that holds kShippedModelName, as a canonical path to that file; empty when none does.
std::string find_shipped_model(const std::vector<std::filesystem::path>& dirs);

/// True when `path` is a checkpoint marked as trained (reads its header only); false for an empty path. Throws
/// FileError naming the file when it cannot be read.
bool checkpoint_is_trained(const std::string& path);
/// "trained model <path>", or "RANDOM WEIGHTS (<path or: no trained model found>): ..." (HDMNetRegistration's
/// describe() without loading the weights).
std::string describe_model(const std::string& path);

class HDMNetRegistration : public RegistrationMethod {
 public:
  /// Loads the checkpoint (throws FileError naming it when it cannot be read).
  explicit HDMNetRegistration(const HDMNetRegistrationOptions& options);
  ~HDMNetRegistration() override;
  HDMNetRegistration(HDMNetRegistration&&) noexcept;
  HDMNetRegistration& operator=(HDMNetRegistration&&) noexcept;

  std::string name() const override { return "hdmnet"; }
  PreprocessOptions preprocessing() const override;
  /// Clouds already voxelised and sampled to preprocessing().num_points (prepare_pair with preprocessing()).
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override;
  /// Raw scans: voxelise, sample (prepare_pair), register (what a user with two scans calls).
  RegistrationResult register_scans(const PointCloud& source, const PointCloud& target);
  /// register_scans plus what the network saw and matched (its input, keypoints of layers 1-3, the coarse
  /// correspondences with their confidences), in the scans' coordinates: for pictures.
  RegistrationDetails register_scans_detailed(const PointCloud& source, const PointCloud& target);

  /// True when the weights come from a trained checkpoint.
  bool trained() const;
  /// The checkpoint's path; empty for random weights.
  const std::string& model_path() const;
  /// "trained model <path>" or "RANDOM WEIGHTS (no trained model found): ..." for reports.
  std::string describe() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hdmnet::model
