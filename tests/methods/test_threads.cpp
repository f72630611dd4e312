// Registrations from several threads at once: one method instance of each kind (the network alone, refined by ICP,
// the robust mode with its RANSAC fallback, RANSAC alone) serves 4 threads, which register the same pairs in
// different orders. Every result equals the serial run's bit for bit: no call changes a process-wide setting or
// shares a random stream with another. The classical stages run on 1 OpenMP thread per call, since Open3D's OpenMP
// reductions sum in a varying order whenever they run on more (serial runs differ at rounding then too).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/runtime.h"
#include "hdmnet/registration/registration.h"
#include "simulated_pairs.h"

using namespace hdmnet;

namespace {

const std::string kModel = std::string(HDMNET_SOURCE_DIR) + "/models/hdmnet_kitti.pt";

// Two simulated urban pairs about 10 m apart (frames 0 and 10 to 10 frames on), and the first with its source turned
// by 150 deg (the robust mode then searches yaw hypotheses).
std::vector<hdmnet::test::SimulatedPair> pairs() {
  std::vector<hdmnet::test::SimulatedPair> out = hdmnet::test::simulated_urban_pairs(21, {0, 10});
  Transform turn = Transform::Identity();
  turn.linear() = Eigen::AngleAxisd(150 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.push_back({transformed(out.front().source, turn), out.front().target, Transform::Identity()});
  return out;
}

struct Outcome {
  Eigen::Matrix4d T;
  double confidence = 0;
  bool valid = false;
  std::string message;
};

Outcome outcome(const RegistrationResult& r) { return {r.T_target_source.matrix(), r.confidence, r.valid, r.message}; }

TEST(Threads, FourThreadsSharingOneMethodGiveTheSerialResults) {
  configure_libraries(2);  // as `main` does: LibTorch's count once, for every thread
  const std::vector<hdmnet::test::SimulatedPair> scans = pairs();
  ASSERT_EQ(scans.size(), 3u);
  const MethodRegistry registry = default_method_registry();
  const std::vector<std::string> names = {"hdmnet", "hdmnet_icp_fast", "hdmnet_robust", "ransac"};
  std::vector<std::unique_ptr<RegistrationMethod>> methods;
  for (const std::string& name : names) {
    std::map<std::string, std::string> settings;
    if (method_uses_model(name)) settings["model"] = kModel;
    MethodConfig config = front_end_config(7, 1, settings);
    methods.push_back(registry.create(name, config));
  }
  const std::size_t jobs = methods.size() * scans.size();
  auto run = [&](std::size_t job) {
    return outcome(register_scans(*methods[job / scans.size()], scans[job % scans.size()].source,
                                  scans[job % scans.size()].target));
  };
  std::vector<Outcome> serial;
  for (std::size_t j = 0; j < jobs; ++j) serial.push_back(run(j));

  constexpr std::size_t kThreads = 4;
  std::vector<std::vector<Outcome>> concurrent(kThreads, std::vector<Outcome>(jobs));
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (std::size_t k = 0; k < jobs; ++k) {
        const std::size_t j = (k + t * 3) % jobs;  // each thread in another order
        concurrent[t][j] = run(j);
      }
    });
  for (std::thread& th : threads) th.join();

  for (std::size_t t = 0; t < kThreads; ++t)
    for (std::size_t j = 0; j < jobs; ++j) {
      const std::string what =
          names[j / scans.size()] + ", pair " + std::to_string(j % scans.size()) + ", thread " + std::to_string(t);
      EXPECT_TRUE(concurrent[t][j].T == serial[j].T) << what << "\n" << concurrent[t][j].T << "\n" << serial[j].T;
      EXPECT_EQ(concurrent[t][j].confidence, serial[j].confidence) << what;
      EXPECT_EQ(concurrent[t][j].valid, serial[j].valid) << what;
      EXPECT_EQ(concurrent[t][j].message, serial[j].message) << what;
    }
  // The turned pair sent the robust mode through its yaw hypotheses (3 samplings and 11 turns).
  const std::string& robust_turned = serial[2 * scans.size() + 2].message;
  EXPECT_NE(robust_turned.find("of 14 hypotheses"), std::string::npos) << robust_turned;
  EXPECT_EQ(model::runtime_threads(), 2);  // no call changed it
}

}  // namespace
