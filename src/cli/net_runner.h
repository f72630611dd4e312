// HDMNet with its keypoints and correspondences for the picture-drawing commands (demo, visualize), behind a
// header without LibTorch so that those commands compile without it (the network lives in net_runner.cpp).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "hdmnet/core/registration_details.h"

namespace hdmnet::cli {

class NetRunner {
 public:
  /// Loads `model_path` (empty: the shipped model if installed, else random weights seeded by `seed`) and sets
  /// LibTorch's thread count (0 = every core).
  NetRunner(const std::string& model_path, uint64_t seed, int threads);
  ~NetRunner();
  bool trained() const;
  /// "trained model PATH" or the RANDOM WEIGHTS warning text.
  std::string describe() const;
  double load_ms() const { return load_ms_; }
  /// Voxelise, sample and register two raw scans; timings in result.stage_times_ms (preprocess, network).
  RegistrationDetails register_scans(const PointCloud& source, const PointCloud& target);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double load_ms_ = 0;
};

}  // namespace hdmnet::cli
