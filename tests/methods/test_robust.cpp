// The robust mode (hdmnet_robust) on simulated scans ~10 m apart, with the shipped model: batched hypotheses equal
// single passes, a source turned by a large yaw is recovered against the known transform, the accept bar decides
// whether yaw hypotheses run, and with nothing confident RANSAC takes over and says so.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "hdmnet/classical/methods.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"
#include "hdmnet/methods/robust_registration.h"
#include "hdmnet/methods/verification.h"
#include "hdmnet/sim/simulate.h"
#include "simulated_pairs.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

namespace {

const std::string kModel = std::string(HDMNET_SOURCE_DIR) + "/models/hdmnet_kitti.pt";

Transform yaw(double deg) {
  Transform R = Transform::Identity();
  R.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return R;
}

// One simulated KITTI-layout pair, frames 0 and 10 of an urban sequence (about 10 m apart), read once.
using SimPair = hdmnet::test::SimulatedPair;
const SimPair& sim_pair() {
  static const SimPair pair = hdmnet::test::simulated_urban_pairs(11, {0}).front();
  return pair;
}

std::unique_ptr<model::HDMNetRegistration> network(double min_confidence = std::nan("")) {
  model::HDMNetRegistrationOptions o;
  o.model_path = kModel;
  o.min_confidence = min_confidence;
  return std::make_unique<model::HDMNetRegistration>(o);
}

geometry::PairError error_of(const RegistrationResult& r, const Transform& truth) {
  return geometry::evaluate_pair(r.T_target_source, truth);
}

}  // namespace

class Robust : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kModel)) GTEST_SKIP() << "no shipped model at " << kModel;
  }
};

TEST_F(Robust, BatchedHypothesesEqualSinglePasses) {
  auto net = network();
  const geometry::PreparedPair in = prepare_pair(sim_pair().source, sim_pair().target, net->preprocessing());
  const PointCloud turned = transformed(in.source, yaw(45));
  const std::vector<RegistrationResult> batch = net->register_sources({in.source, turned}, in.target, 2);
  ASSERT_EQ(batch.size(), 2u);
  const RegistrationResult one = net->register_pair(in.source, in.target);
  const RegistrationResult two = net->register_pair(turned, in.target);
  EXPECT_TRUE(batch[0].T_target_source.isApprox(one.T_target_source, 1e-4));
  EXPECT_TRUE(batch[1].T_target_source.isApprox(two.T_target_source, 1e-4));
  EXPECT_NEAR(batch[0].confidence, one.confidence, 1e-4 * one.confidence);
  EXPECT_NEAR(batch[1].confidence, two.confidence, 1e-4 * two.confidence);
  EXPECT_EQ(batch[0].valid, one.valid);
}

TEST_F(Robust, RecoversASourceTurnedByALargeYaw) {
  RobustRegistration robust(network(), nullptr);
  for (const double deg : {90.0, 180.0, 240.0}) {
    // The source turned about its sensor: the ground truth becomes T * Rz^-1.
    const PointCloud source = transformed(sim_pair().source, yaw(deg));
    const Transform truth = sim_pair().T_target_source * yaw(deg).inverse();
    const geometry::PreparedPair in = prepare_pair(source, sim_pair().target, robust.preprocessing());
    const RegistrationResult r = robust.register_pair(in.source, in.target);
    const geometry::PairError e = error_of(r, truth);
    EXPECT_TRUE(r.valid) << deg << " deg: " << r.message;
    EXPECT_TRUE(e.success) << deg << " deg: RTE " << e.rte_m << " m, RRE " << e.rre_deg << " deg; " << r.message;
    EXPECT_NE(r.message.find("yaw"), std::string::npos) << deg << " deg: a yaw hypothesis is kept: " << r.message;
    EXPECT_TRUE(r.stage_times_ms.count("yaw_hypotheses")) << deg;
  }
}

TEST_F(Robust, TheAcceptBarAndTheSamplingsAgreementDecideWhetherYawHypothesesRun) {
  const SimPair& p = sim_pair();
  RobustRegistrationOptions never;
  never.accept_confidence = 0;  // any valid sampling is kept
  RobustRegistration quick(network(), nullptr, never);
  const geometry::PreparedPair in = prepare_pair(p.source, p.target, quick.preprocessing());
  const RegistrationResult a = quick.register_pair(in.source, in.target);
  ASSERT_TRUE(a.valid) << a.message;
  EXPECT_FALSE(a.stage_times_ms.count("yaw_hypotheses"));
  EXPECT_NE(a.message.find("of 3 hypotheses"), std::string::npos) << a.message;
  EXPECT_TRUE(error_of(a, p.T_target_source).success);
  EXPECT_NE(a.message.find("2 of the other 2 samplings agree"), std::string::npos) << a.message;

  // Samplings that must agree exactly never do (their estimates differ by float noise at least): search.
  RobustRegistrationOptions strict = never;
  strict.agree_rte_m = 0;
  RobustRegistration picky(network(), nullptr, strict);
  const RegistrationResult c = picky.register_pair(in.source, in.target);
  EXPECT_TRUE(c.stage_times_ms.count("yaw_hypotheses"));
  EXPECT_NE(c.message.find("0 of the other 2 samplings agree"), std::string::npos) << c.message;

  RobustRegistrationOptions always;
  always.accept_confidence = std::numeric_limits<double>::infinity();
  RobustRegistration thorough(network(), nullptr, always);
  const RegistrationResult b = thorough.register_pair(in.source, in.target);
  EXPECT_TRUE(b.stage_times_ms.count("yaw_hypotheses"));
  EXPECT_NE(b.message.find("of 14 hypotheses"), std::string::npos) << b.message;  // 3 samplings + 11 yaws
  EXPECT_GE(b.confidence, a.confidence);  // the most confident of more hypotheses
  EXPECT_TRUE(error_of(b, p.T_target_source).success) << b.message;
}

TEST_F(Robust, WithNothingConfidentRansacTakesOverAndSaysSo) {
  const SimPair& p = sim_pair();
  // A threshold no estimate reaches: every hypothesis is declined.
  RobustRegistration with_fallback(network(1.0), make_ransac_method());
  const geometry::PreparedPair in = prepare_pair(p.source, p.target, with_fallback.preprocessing());
  const RegistrationResult r = with_fallback.register_pair(in.source, in.target);
  EXPECT_NE(r.message.find("ransac fallback"), std::string::npos) << r.message;
  EXPECT_GT(r.timings.fallback_ms, 0.0);
  EXPECT_TRUE(r.valid) << r.message;
  const geometry::PairError e = error_of(r, p.T_target_source);
  EXPECT_TRUE(e.success) << "RTE " << e.rte_m << " RRE " << e.rre_deg;

  RobustRegistration alone(network(1.0), nullptr);
  const RegistrationResult d = alone.register_pair(in.source, in.target);
  EXPECT_FALSE(d.valid);
  EXPECT_TRUE(d.declined);
  EXPECT_NE(d.message.find("no fallback"), std::string::npos) << d.message;
}

TEST_F(Robust, NuScenesMountingGivesTheKittiAxesResultInTheScansAxes) {
  // The same pair in nuScenes LIDAR_TOP axes (x right, y forward): p_nus = M^-1 p_kitti. Told the mounting, the
  // network sees the KITTI-axes clouds again, so its estimate is the KITTI one moved into nuScenes axes.
  const Transform M = model::sensor_mounting("nuscenes");
  EXPECT_TRUE((M * Eigen::Vector3d(0, 1, 0)).isApprox(Eigen::Vector3d(1, 0, 0), 1e-12)) << "LIDAR_TOP's y is forward";
  auto kitti = network();
  const geometry::PreparedPair in = prepare_pair(sim_pair().source, sim_pair().target, kitti->preprocessing());
  const RegistrationResult a = kitti->register_pair(in.source, in.target);
  model::HDMNetRegistrationOptions o;
  o.model_path = kModel;
  o.T_kitti_sensor = M;
  model::HDMNetRegistration nus(o);
  const RegistrationResult b =
      nus.register_pair(transformed(in.source, M.inverse()), transformed(in.target, M.inverse()));
  EXPECT_TRUE(b.T_target_source.isApprox(M.inverse() * a.T_target_source * M, 1e-4));
  EXPECT_NEAR(b.confidence, a.confidence, 1e-4 * a.confidence);
  const Transform truth = M.inverse() * sim_pair().T_target_source * M;
  EXPECT_EQ(error_of(b, truth).success, error_of(a, sim_pair().T_target_source).success);
  EXPECT_THROW(model::sensor_mounting("velodyne"), Error);

  // A model trained in nuScenes axes (the trainer writes metadata sensor_axes): nuScenes scans go in unturned.
  const hdmnet::test::TempDir dir;
  model::write_checkpoint_with_metadata(kModel, dir.file("nus.pt"), "sensor_axes", "\"nuscenes\"");
  o.model_path = dir.file("nus.pt");
  model::HDMNetRegistration trained_in_nus(o);
  const PointCloud s_nus = transformed(in.source, M.inverse()), t_nus = transformed(in.target, M.inverse());
  const RegistrationResult c = trained_in_nus.register_pair(s_nus, t_nus);
  model::HDMNetRegistrationOptions plain;
  plain.model_path = kModel;
  const RegistrationResult d = model::HDMNetRegistration(plain).register_pair(s_nus, t_nus);
  EXPECT_TRUE(c.T_target_source.isApprox(d.T_target_source, 1e-6));
}

namespace {

// The robust mode of the shipped model with the calibrated verification and RANSAC, for scans in `mounting`'s axes.
RobustRegistration robust_for(const std::string& mounting, double min_confidence, double accept) {
  model::HDMNetRegistrationOptions o;
  o.model_path = kModel;
  o.min_confidence = min_confidence;
  o.T_kitti_sensor = model::sensor_mounting(mounting);
  RobustRegistrationOptions r;
  r.accept_confidence = accept;
  return RobustRegistration(std::make_unique<model::HDMNetRegistration>(o), make_ransac_method(), r,
                            VerificationOptions::calibrated());
}

// Registers the pair in KITTI axes and in nuScenes axes (p_nus = M^-1 p_kitti, told the mounting): the same answer,
// moved into the scans' axes, with the same hypothesis kept and the same verdict. (Within 1 cm and 0.05 deg: turning
// the source about z in either axes rounds its floats differently, and the network's estimate moves by that much.)
void expect_same_in_both_axes(const PointCloud& source_kitti, const PointCloud& target_kitti, double min_confidence,
                              double accept, const std::string& what) {
  const Transform M = model::sensor_mounting("nuscenes");
  RobustRegistration kitti = robust_for("kitti", min_confidence, accept);
  RobustRegistration nus = robust_for("nuscenes", min_confidence, accept);
  const geometry::PreparedPair a_in = prepare_pair(source_kitti, target_kitti, kitti.preprocessing());
  const geometry::PreparedPair b_in =
      prepare_pair(transformed(source_kitti, M.inverse()), transformed(target_kitti, M.inverse()), nus.preprocessing());
  const RegistrationResult a = kitti.register_pair(a_in.source, a_in.target);
  const RegistrationResult b = nus.register_pair(b_in.source, b_in.target);
  const Transform b_in_kitti = M * b.T_target_source * M.inverse();
  EXPECT_LT(geometry::rte_m(b_in_kitti, a.T_target_source), 0.01) << what;
  EXPECT_LT(geometry::rre_deg(b_in_kitti, a.T_target_source), 0.05) << what;
  EXPECT_EQ(a.valid, b.valid) << what << ": " << a.message << " | " << b.message;
  EXPECT_EQ(a.message.substr(0, 40), b.message.substr(0, 40)) << what;
  EXPECT_NEAR(a.verification.overlap, b.verification.overlap, 0.01) << what;
  EXPECT_EQ(a.timings.fallback_ms > 0, b.timings.fallback_ms > 0) << what;
}

}  // namespace

TEST_F(Robust, TheSameScansGiveTheSameAnswerInAnyMounting) {
  const SimPair& p = sim_pair();
  const double kNaN = std::numeric_limits<double>::quiet_NaN();
  expect_same_in_both_axes(p.source, p.target, kNaN, kNaN, "the samplings");
  expect_same_in_both_axes(transformed(p.source, yaw(150)), p.target, kNaN, std::numeric_limits<double>::infinity(),
                           "yaw hypotheses");
  expect_same_in_both_axes(p.source, p.target, 1.0, kNaN, "the fallback");  // every hypothesis declined
}

TEST_F(Robust, ARealNuScenesPairGivesTheSameAnswerInItsOwnAndInKittiAxes) {
  const fs::path dir = fs::path(HDMNET_SOURCE_DIR) / "../shared/data/nuscenes_lidar_top/sequences/91/velodyne";
  if (!fs::exists(dir / "000002.bin")) GTEST_SKIP() << "no real nuScenes scans at " << dir;
  // The files are in LIDAR_TOP's axes: into KITTI's, p_kitti = M p_nus.
  const Transform M = model::sensor_mounting("nuscenes");
  const PointCloud s = transformed(io::read_point_cloud((dir / "000002.bin").string()), M);
  const PointCloud t = transformed(io::read_point_cloud((dir / "000000.bin").string()), M);
  const double kNaN = std::numeric_limits<double>::quiet_NaN();
  expect_same_in_both_axes(s, t, kNaN, kNaN, "real nuScenes 2 -> 0");
  expect_same_in_both_axes(s, t, 1.0, kNaN, "real nuScenes 2 -> 0, the fallback");
}

TEST(RobustOptions, BadOptionsAreErrors) {
  if (!fs::exists(kModel)) GTEST_SKIP() << "no shipped model at " << kModel;
  RobustRegistrationOptions o;
  o.samplings = 0;
  EXPECT_THROW(RobustRegistration(network(), nullptr, o), Error);
  o = {};
  o.yaw_step_deg = 400;
  EXPECT_THROW(RobustRegistration(network(), nullptr, o), Error);
  EXPECT_THROW(RobustRegistration(nullptr, nullptr), Error);
}
