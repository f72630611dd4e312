// What a learned registration saw and matched, for pictures (the paper's Fig. 5): the network's input, its
// keypoints per layer and its coarse correspondences, all in the scans' own coordinates. Plain Eigen and std
// types, so that code drawing them needs no LibTorch.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/registration/registration.h"

namespace hdmnet {

/// One correspondence: a source keypoint (source frame), its virtual correspondence (target frame), its weight in
/// the layer's Kabsch step: the network's confidence in it (0 where the fine layers' view limit left it out).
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
  /// The fine layers' correspondences (index 0 = layer 1, 1 = layer 2), one per source keypoint of the layer, of the
  /// last fine pass: the weighted Kabsch of each layer's matches is its estimate.
  std::array<std::vector<KeypointMatch>, 2> fine_matches;
  /// Each layer's cumulative estimate (index 0 = layer 1, the final one; 2 = the coarse layer 3).
  std::array<Transform, 3> layer_T_target_source{Transform::Identity(), Transform::Identity(), Transform::Identity()};
};

/// Where a learned registration's error comes from, against a ground truth (per-layer diagnostics, the paper's Fig. 5).
struct LayerDiagnostics {
  std::array<geometry::PairError, 3>
      layer_errors;  ///< each layer's estimate; index 0 = layer 1 (the result), 2 = layer 3
  /// Per layer: the share of source keypoints that, moved by the ground truth, have a target keypoint within the
  /// radius (what any keypoint matching is bounded by).
  std::array<double, 3> repeatability{};
  /// Of the `top` most confident coarse correspondences, how many lie within the radius of where the ground truth
  /// puts their source keypoint.
  int coarse_top_inliers = 0;
  int coarse_top = 0;
};
LayerDiagnostics diagnose_layers(const RegistrationDetails& details, const Transform& T_gt, double radius_m = 1.0,
                                 int top = 5);

}  // namespace hdmnet
