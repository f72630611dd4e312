#include <gtest/gtest.h>

#include <cmath>

#include "hdmnet/geometry/metrics.h"

using namespace hdmnet;

namespace {
Transform make(double yaw_deg, double x, double y, double z) {
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(yaw_deg * M_PI / 180.0, 0, 0);
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}
}  // namespace

TEST(Metrics, RteAndRreByHand) {
  const Transform gt = make(10, 1, 2, 3);
  const Transform est = make(13, 4, 6, 3);  // translation off by (3, 4, 0): 5 m; rotation off by 3 deg
  EXPECT_NEAR(geometry::rte_m(est, gt), 5.0, 1e-12);
  EXPECT_NEAR(geometry::rre_deg(est, gt), 3.0, 1e-9);
  EXPECT_NEAR(geometry::rre_deg(gt, gt), 0.0, 1e-6);
  // 180 degrees: the clip keeps acos defined.
  EXPECT_NEAR(geometry::rre_deg(make(180, 0, 0, 0), make(0, 0, 0, 0)), 180.0, 1e-6);
}

TEST(Metrics, SuccessThresholdsAreStrict) {
  const Transform gt = make(0, 0, 0, 0);
  EXPECT_TRUE(geometry::evaluate_pair(make(4.9, 1.99, 0, 0), gt).success);
  EXPECT_FALSE(geometry::evaluate_pair(make(0, 2.0, 0, 0), gt).success);  // RTE < 2 m, not <=
  EXPECT_FALSE(geometry::evaluate_pair(make(5.001, 0, 0, 0), gt).success);
}

TEST(Metrics, SuccessRuleOnErrorsAlone) {
  const geometry::SuccessCriteria c{1.0, 2.0};
  EXPECT_TRUE(c.met(0.99, 1.99));
  EXPECT_FALSE(c.met(1.0, 0.0));  // strict on both
  EXPECT_FALSE(c.met(0.0, 2.0));
  EXPECT_FALSE(c.met(std::nan(""), 0.0));  // no error measured: no success
  EXPECT_FALSE(c.met(0.0, std::nan("")));
}

TEST(Metrics, SummaryOverSuccessfulPairsWithPopulationStd) {
  // Successful RTEs 0.1, 0.2, 0.3, 0.6: mean 0.3; population variance (0.04+0.01+0+0.09)/4 = 0.035.
  // RREs 1, 2, 3, 2: mean 2; population variance (1+0+1+0)/4 = 0.5. One failure does not enter the statistics.
  std::vector<geometry::PairError> e = {
      {0.1, 1, true}, {0.2, 2, true}, {0.3, 3, true}, {0.6, 2, true}, {3.0, 20, false},
  };
  const geometry::ErrorSummary s = summarize(e);
  EXPECT_EQ(s.pairs, 5u);
  EXPECT_EQ(s.successes, 4u);
  EXPECT_DOUBLE_EQ(s.recall, 0.8);
  EXPECT_NEAR(s.rte_mean_m, 0.3, 1e-12);
  EXPECT_NEAR(s.rte_std_m, std::sqrt(0.035), 1e-12);
  EXPECT_NEAR(s.rre_mean_deg, 2.0, 1e-12);
  EXPECT_NEAR(s.rre_std_deg, std::sqrt(0.5), 1e-12);
}

TEST(Metrics, SummaryWithoutSuccessesHasNaNStatistics) {
  const geometry::ErrorSummary s = geometry::summarize({{3.0, 20, false}});
  EXPECT_EQ(s.recall, 0.0);
  EXPECT_TRUE(std::isnan(s.rte_mean_m));
  EXPECT_TRUE(std::isnan(s.rre_std_deg));
  EXPECT_EQ(geometry::summarize({}).pairs, 0u);
}

TEST(Metrics, RecallCurves) {
  std::vector<geometry::PairError> e = {{0.1, 0.5, true}, {0.5, 1.5, true}, {1.5, 4.0, true}, {5.0, 30, false}};
  EXPECT_EQ(recall_curve_rte(e, {0.0, 0.2, 1.0, 2.0, 10.0}), (std::vector<double>{0, 0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(recall_curve_rre(e, {1.0, 5.0}), (std::vector<double>{0.25, 0.75}));
}
