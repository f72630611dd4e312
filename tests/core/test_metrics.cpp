#include <gtest/gtest.h>

#include <cmath>

#include "hdmnet/core/metrics.h"
#include "hdmnet/core/registration_details.h"

using namespace hdmnet;

namespace {
Transform make(double yaw_deg, double x, double y, double z) {
  Transform T = Transform::Identity();
  T.linear() = rotation_from_ypr(yaw_deg * M_PI / 180.0, 0, 0);
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}
}  // namespace

TEST(Metrics, RteAndRreByHand) {
  const Transform gt = make(10, 1, 2, 3);
  const Transform est = make(13, 4, 6, 3);  // translation off by (3, 4, 0): 5 m; rotation off by 3 deg
  EXPECT_NEAR(rte_m(est, gt), 5.0, 1e-12);
  EXPECT_NEAR(rre_deg(est, gt), 3.0, 1e-9);
  EXPECT_NEAR(rre_deg(gt, gt), 0.0, 1e-6);
  // 180 degrees: the clip keeps acos defined.
  EXPECT_NEAR(rre_deg(make(180, 0, 0, 0), make(0, 0, 0, 0)), 180.0, 1e-6);
}

TEST(Metrics, SuccessThresholdsAreStrict) {
  const Transform gt = make(0, 0, 0, 0);
  EXPECT_TRUE(evaluate_pair(make(4.9, 1.99, 0, 0), gt).success);
  EXPECT_FALSE(evaluate_pair(make(0, 2.0, 0, 0), gt).success);  // RTE < 2 m, not <=
  EXPECT_FALSE(evaluate_pair(make(5.001, 0, 0, 0), gt).success);
}

TEST(Metrics, SuccessRuleOnErrorsAlone) {
  const SuccessCriteria c{1.0, 2.0};
  EXPECT_TRUE(c.met(0.99, 1.99));
  EXPECT_FALSE(c.met(1.0, 0.0));  // strict on both
  EXPECT_FALSE(c.met(0.0, 2.0));
  EXPECT_FALSE(c.met(std::nan(""), 0.0));  // no error measured: no success
  EXPECT_FALSE(c.met(0.0, std::nan("")));
}

TEST(Metrics, SummaryOverSuccessfulPairsWithPopulationStd) {
  // Successful RTEs 0.1, 0.2, 0.3, 0.6: mean 0.3; population variance (0.04+0.01+0+0.09)/4 = 0.035.
  // RREs 1, 2, 3, 2: mean 2; population variance (1+0+1+0)/4 = 0.5. One failure does not enter the statistics.
  std::vector<PairError> e = {
      {0.1, 1, true}, {0.2, 2, true}, {0.3, 3, true}, {0.6, 2, true}, {3.0, 20, false},
  };
  const ErrorSummary s = summarize(e);
  EXPECT_EQ(s.pairs, 5u);
  EXPECT_EQ(s.successes, 4u);
  EXPECT_DOUBLE_EQ(s.recall, 0.8);
  EXPECT_NEAR(s.rte_mean_m, 0.3, 1e-12);
  EXPECT_NEAR(s.rte_std_m, std::sqrt(0.035), 1e-12);
  EXPECT_NEAR(s.rre_mean_deg, 2.0, 1e-12);
  EXPECT_NEAR(s.rre_std_deg, std::sqrt(0.5), 1e-12);
}

TEST(Metrics, SummaryWithoutSuccessesHasNaNStatistics) {
  const ErrorSummary s = summarize({{3.0, 20, false}});
  EXPECT_EQ(s.recall, 0.0);
  EXPECT_TRUE(std::isnan(s.rte_mean_m));
  EXPECT_TRUE(std::isnan(s.rre_std_deg));
  EXPECT_EQ(summarize({}).pairs, 0u);
}

TEST(Metrics, RecallCurves) {
  std::vector<PairError> e = {{0.1, 0.5, true}, {0.5, 1.5, true}, {1.5, 4.0, true}, {5.0, 30, false}};
  EXPECT_EQ(recall_curve_rte(e, {0.0, 0.2, 1.0, 2.0, 10.0}), (std::vector<double>{0, 0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(recall_curve_rre(e, {1.0, 5.0}), (std::vector<double>{0.25, 0.75}));
}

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
