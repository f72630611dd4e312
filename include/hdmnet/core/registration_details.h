// What a learned registration saw and matched, for pictures (the paper's Fig. 5): the network's input, its
// keypoints per layer and its coarse correspondences, all in the scans' own coordinates. Plain Eigen and std
// types, so that code drawing them needs no LibTorch.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "hdmnet/core/point_cloud.h"
#include "hdmnet/core/registration.h"

namespace hdmnet {

/// One correspondence: a source keypoint (source frame), its virtual correspondence (target frame), the
/// network's confidence in it.
struct KeypointMatch {
  Eigen::Vector3d source = Eigen::Vector3d::Zero();
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  double confidence = 0.0;
};

struct RegistrationDetails {
  RegistrationResult result;
  PointCloud source, target;  ///< the preprocessed clouds the network took (voxelised and sampled)
  /// Keypoints of layers 1, 2, 3 (index 0 = layer 1, the densest), source frame / target frame.
  std::array<std::vector<Eigen::Vector3f>, 3> source_keypoints, target_keypoints;
  /// The coarse (layer-3) correspondences, one per layer-3 source keypoint.
  std::vector<KeypointMatch> coarse_matches;
};

}  // namespace hdmnet
