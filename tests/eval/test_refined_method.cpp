// The ICP refinement wrapper (hdmnet_icp = HDMNet then ICP): a base estimate inside ICP's basin comes out at the
// known transform, the base sees the number of points it asks for, and a failed base estimate is passed on.
#include <gtest/gtest.h>

#include <cmath>

#include "classical/synthetic_scene.h"
#include "hdmnet/classical/registry.h"
#include "hdmnet/geometry/metrics.h"

namespace hdmnet {
namespace {

// A stand-in for the network: returns a fixed estimate and records the input size it was given.
class FixedEstimate : public RegistrationMethod {
 public:
  FixedEstimate(Transform T, bool valid, std::size_t num_points, std::size_t* seen)
      : T_(T), valid_(valid), num_points_(num_points), seen_(seen) {}
  std::string name() const override { return "fixed"; }
  geometry::PreprocessOptions preprocessing() const override {
    geometry::PreprocessOptions p;
    p.num_points = num_points_;
    return p;
  }
  RegistrationResult register_pair(const PointCloud& source, const PointCloud&) override {
    *seen_ = source.size();
    RegistrationResult r;
    r.T_target_source = T_;
    r.valid = valid_;
    if (!valid_) r.message = "declined";
    return r;
  }

 private:
  Transform T_;
  bool valid_;
  std::size_t num_points_;
  std::size_t* seen_;
};

struct Fixture {
  Transform T_gt = Transform::Identity();
  PointCloud source, target;
  Fixture() {
    T_gt.linear() = geometry::rotation_from_ypr(0.05, 0.0, 0.0);
    T_gt.translation() = Eigen::Vector3d(2.0, -0.5, 0.05);
    geometry::PreprocessOptions p;
    p.num_points = 8000;
    target = preprocess(test::structured_scene(1), p);
    source = preprocess(transformed(test::structured_scene(2), T_gt.inverse()), p);
  }
};

MethodRegistry registry_with(Transform estimate, bool valid, std::size_t* seen) {
  MethodRegistry r;
  r.add("fixed", "Fixed", [=](MethodConfig&) { return std::make_unique<FixedEstimate>(estimate, valid, 2000, seen); });
  add_refined_method(r, "fixed_icp", "Fixed + ICP", "fixed");
  return r;
}

TEST(RefinedMethod, IcpTakesAnEstimateInItsBasinToTheTruth) {
  Fixture f;
  Transform start = f.T_gt;  // off by 0.5 m and 1.5 deg
  start.translation() += Eigen::Vector3d(0.4, 0.3, 0.0);
  start.linear() = geometry::rotation_from_ypr(0.05 + 1.5 * M_PI / 180, 0.0, 0.0);
  std::size_t seen = 0;
  MethodConfig c;
  c.preprocess.num_points = 8000;
  auto m = registry_with(start, true, &seen).create("fixed_icp", c);
  EXPECT_EQ(m->name(), "fixed_icp");
  const RegistrationResult r = m->register_pair(f.source, f.target);
  ASSERT_TRUE(r.valid) << r.message;
  EXPECT_EQ(seen, 2000u);  // the base got a subsample of the size it asked for
  const geometry::PairError before = geometry::evaluate_pair(start, f.T_gt),
                            after = geometry::evaluate_pair(r.T_target_source, f.T_gt);
  EXPECT_GT(before.rte_m, 0.4);
  EXPECT_LT(after.rte_m, 0.1);
  EXPECT_LT(after.rre_deg, 0.3);
  EXPECT_TRUE(r.stage_times_ms.count("fixed"));  // the base, as a finer stage
  EXPECT_GT(r.timings.refinement_ms, 0.0);
}

TEST(RefinedMethod, GicpOnSubsamplesAlsoReachesTheTruth) {
  Fixture f;
  Transform start = f.T_gt;
  start.translation() += Eigen::Vector3d(0.4, 0.3, 0.0);
  start.linear() = geometry::rotation_from_ypr(0.05 + 1.5 * M_PI / 180, 0.0, 0.0);
  for (const char* kind : {"gicp", "p2pl"}) {
    std::size_t seen = 0;
    MethodConfig c;
    c.preprocess.num_points = 8000;
    c.settings = {
        {"icp_kind", kind}, {"icp_source_points", "2000"}, {"icp_target_points", "4000"}, {"icp_relative", "1e-4"}};
    auto m = registry_with(start, true, &seen).create("fixed_icp", c);
    const RegistrationResult r = m->register_pair(f.source, f.target);
    ASSERT_TRUE(r.valid) << kind << ": " << r.message;
    const geometry::PairError after = geometry::evaluate_pair(r.T_target_source, f.T_gt);
    EXPECT_LT(after.rte_m, 0.1) << kind;
    EXPECT_LT(after.rre_deg, 0.3) << kind;
    EXPECT_LE(r.inliers, 2000u) << kind << ": ICP ran on the 2000-point subsample";
  }
  MethodConfig bad;
  bad.settings = {{"icp_kind", "ndt"}};
  std::size_t seen = 0;
  EXPECT_THROW(registry_with(start, true, &seen).create("fixed_icp", bad), Error);
}

// The fast preset (hdmnet_icp_fast): its defaults are the preset's, options still override them, and from the same
// start it reaches the truth on its subsamples.
TEST(RefinedMethod, TheFastPresetRefinesOnItsSubsamplesAndOptionsOverrideIt) {
  Fixture f;
  Transform start = f.T_gt;
  start.translation() += Eigen::Vector3d(0.4, 0.3, 0.0);
  start.linear() = geometry::rotation_from_ypr(0.05 + 1.5 * M_PI / 180, 0.0, 0.0);
  std::size_t seen = 0;
  MethodRegistry reg;
  reg.add("fixed", "Fixed", [&](MethodConfig&) { return std::make_unique<FixedEstimate>(start, true, 2000, &seen); });
  add_refined_method(reg, "fixed_icp_fast", "Fixed + fast ICP", "fixed", fast_refinement());
  MethodConfig c;
  c.preprocess.num_points = 8000;
  const RegistrationResult r = reg.create("fixed_icp_fast", c)->register_pair(f.source, f.target);
  ASSERT_TRUE(r.valid) << r.message;
  const geometry::PairError after = geometry::evaluate_pair(r.T_target_source, f.T_gt);
  EXPECT_LT(after.rte_m, 0.1);
  EXPECT_LT(after.rre_deg, 0.3);
  EXPECT_LE(r.inliers, 2048u) << "ICP ran on the preset's 2048-point source subsample";
  c.settings = {{"icp_source_points", "1000"}};
  const RegistrationResult r1000 = reg.create("fixed_icp_fast", c)->register_pair(f.source, f.target);
  ASSERT_TRUE(r1000.valid) << r1000.message;
  EXPECT_LE(r1000.inliers, 1000u) << "the option overrides the preset";
}

TEST(RefinedMethod, AFailedBaseEstimateIsPassedOnNotRefined) {
  Fixture f;
  std::size_t seen = 0;
  MethodConfig c;
  c.preprocess.num_points = 8000;
  auto m = registry_with(Transform::Identity(), false, &seen).create("fixed_icp", c);
  const RegistrationResult r = m->register_pair(f.source, f.target);
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.message, "declined");
}

TEST(RefinedMethod, OptionsAreReadAndUnknownOnesRejected) {
  std::size_t seen = 0;
  MethodConfig c;
  c.settings = {{"icp_max_iterations", "20"}, {"icp_bogus", "1"}};
  EXPECT_THROW(registry_with(Transform::Identity(), true, &seen).create("fixed_icp", c), Error);
}

}  // namespace
}  // namespace hdmnet
