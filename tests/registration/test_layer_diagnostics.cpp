// Each layer's error, keypoint repeatability and coarse inliers of RegistrationDetails, against hand computations.
#include <gtest/gtest.h>

#include "hdmnet/registration/registration_details.h"

using namespace hdmnet;

TEST(LayerDiagnostics, ByHand) {
  // Ground truth: a shift by (10, 0, 0).
  Transform T_gt = Transform::Identity();
  T_gt.translation() = Eigen::Vector3d(10, 0, 0);
  RegistrationDetails d;
  // Layer 3 off by 0.5 m in y, layer 2 by 0.1 m, layer 1 exact.
  for (int l = 0; l < 3; ++l) {
    d.layer_T_target_source[static_cast<std::size_t>(l)] = T_gt;
    d.layer_T_target_source[static_cast<std::size_t>(l)].translation().y() = l == 2 ? 0.5 : l == 1 ? 0.1 : 0.0;
  }
  // Layer 1: source keypoints (0,0,0) and (5,0,0) land on (10,0,0) and (15,0,0); a target keypoint 0.3 m from the
  // first and none near the second -> 50%. Layers 2 and 3: one keypoint each, repeated -> 100%.
  d.source_keypoints[0] = {{0, 0, 0}, {5, 0, 0}};
  d.target_keypoints[0] = {{10.3f, 0, 0}, {40, 0, 0}};
  for (std::size_t l = 1; l < 3; ++l) {
    d.source_keypoints[l] = {{1, 1, 0}};
    d.target_keypoints[l] = {{11, 1, 0}};
  }
  // Coarse matches: confidences 0.9 (0.2 m off), 0.8 (3 m off), 0.7 (exact), 0.1 (exact).
  d.coarse_matches = {{{0, 0, 0}, {10.2, 0, 0}, 0.9},
                      {{1, 0, 0}, {14, 0, 0}, 0.8},
                      {{2, 0, 0}, {12, 0, 0}, 0.7},
                      {{3, 0, 0}, {13, 0, 0}, 0.1}};
  const LayerDiagnostics g = diagnose_layers(d, T_gt, 1.0, 3);
  EXPECT_NEAR(g.layer_errors[2].rte_m, 0.5, 1e-12);
  EXPECT_NEAR(g.layer_errors[1].rte_m, 0.1, 1e-12);
  EXPECT_NEAR(g.layer_errors[0].rte_m, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(g.repeatability[0], 0.5);
  EXPECT_DOUBLE_EQ(g.repeatability[1], 1.0);
  EXPECT_DOUBLE_EQ(g.repeatability[2], 1.0);
  EXPECT_EQ(g.coarse_top, 3);
  EXPECT_EQ(g.coarse_top_inliers, 2);  // 0.9 and 0.7 are within 1 m; 0.8 is not; 0.1 is not among the top 3
  EXPECT_EQ(diagnose_layers(d, T_gt, 1.0, 10).coarse_top, 4);
}
