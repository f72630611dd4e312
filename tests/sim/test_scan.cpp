// Sensor models, routes and drives, and single sweeps: geometry, effects, motion distortion, point counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "hdmnet/core/error.h"
#include "hdmnet/sim/realism.h"
#include "hdmnet/sim/scan.h"
#include "sim_test_util.h"
#include "test_util.h"

using namespace hdmnet;
using namespace hdmnet::sim;

TEST(Sensor, Hdl64eHasKittisUnevenBeamElevations) {
  const SensorModel s = hdl64e_kitti();
  ASSERT_EQ(s.num_beams(), 64);
  EXPECT_DOUBLE_EQ(s.elevations_deg.front(), 2.0);
  EXPECT_NEAR(s.elevations_deg.back(), -24.9, 1e-9);
  for (int b = 1; b < 64; ++b) EXPECT_LT(s.elevations_deg[b], s.elevations_deg[b - 1]) << b;
  // Upper block in 1/3 deg steps, lower block in ~0.52 deg steps, 0.5 deg between the blocks.
  for (int b = 1; b < 32; ++b) EXPECT_NEAR(s.elevations_deg[b - 1] - s.elevations_deg[b], 1.0 / 3.0, 1e-9);
  EXPECT_NEAR(s.elevations_deg[31] - s.elevations_deg[32], 0.5, 1e-2);
  for (int b = 33; b < 64; ++b) EXPECT_NEAR(s.elevations_deg[b - 1] - s.elevations_deg[b], 16.07 / 31.0, 1e-9);
  EXPECT_NEAR(s.T_ego_sensor.translation().z(), 1.73, 1e-12);
  EXPECT_NEAR(s.azimuth_step_deg(), 0.1728, 1e-3);
  EXPECT_DOUBLE_EQ(s.sweep_duration_s(), 0.1);
  EXPECT_NO_THROW(s.validate());
}

TEST(Sensor, Hdl32eSpansItsFieldEvenly) {
  const SensorModel s = hdl32e_nuscenes();
  ASSERT_EQ(s.num_beams(), 32);
  EXPECT_NEAR(s.elevations_deg.front(), 10.67, 1e-9);
  EXPECT_NEAR(s.elevations_deg.back(), -30.67, 1e-9);
  for (int b = 1; b < 32; ++b) EXPECT_NEAR(s.elevations_deg[b - 1] - s.elevations_deg[b], 41.34 / 31.0, 1e-9);
  EXPECT_NEAR(s.T_ego_sensor.translation().z(), 1.84, 0.01);
  EXPECT_DOUBLE_EQ(s.sweep_duration_s(), 0.05);
  EXPECT_THROW(sensor_by_name("hdl128"), Error);
}

TEST(Sensor, TheBuiltInProfilesAreTheModelsTheyReplaced) {
  // The two sensors written into code before they became profiles, rebuilt here from their formulas: every number
  // must come back bit for bit (their simulated scans stay the same for a seed), except the HDL-32E car's roof.
  const SensorModel k = sensor_by_name("hdl64e");
  ASSERT_EQ(k.num_beams(), 64);
  for (int i = 0; i < 32; ++i) {
    EXPECT_EQ(k.elevations_deg[i], 2.0 - i / 3.0) << i;
    EXPECT_EQ(k.elevations_deg[32 + i], -8.83 + (-24.9 + 8.83) * i / 31.0) << i;
    EXPECT_EQ(k.beam_height_offsets_m[i], 0.20);
    EXPECT_EQ(k.beam_height_offsets_m[32 + i], 0.13);
  }
  EXPECT_EQ(k.azimuth_columns, 2083);
  EXPECT_EQ(k.min_range_m, 2.5);
  EXPECT_EQ(k.max_range_m, 120.0);
  EXPECT_TRUE(k.T_ego_sensor.linear().isIdentity(0.0));
  EXPECT_EQ(k.T_ego_sensor.translation(), Eigen::Vector3d(0.0, 0.0, 1.73));
  ASSERT_EQ(k.ego_body.size(), 2u);
  EXPECT_EQ(k.ego_body[0].min_m, Eigen::Vector3d(-1.65, -0.82, 0.20));
  EXPECT_EQ(k.ego_body[1].max_m, Eigen::Vector3d(0.24, 0.70, 1.19));
  EXPECT_TRUE(k.counter_clockwise);

  const SensorModel n = sensor_by_name("hdl32e");
  for (int i = 0; i < 32; ++i) EXPECT_EQ(n.elevations_deg[i], 10.67 + (-30.67 - 10.67) * i / 31.0) << i;
  const Eigen::Quaterniond q(0.7077955119163518, -0.006492242056004365, 0.010646214713995808, -0.7063073142877817);
  EXPECT_EQ(n.T_ego_sensor.linear(), q.normalized().toRotationMatrix());
  EXPECT_EQ(n.T_ego_sensor.translation(), Eigen::Vector3d(0.943713, 0.0, 1.84023));
  EXPECT_EQ(n.azimuth_columns, 1085);
  EXPECT_EQ(n.rotation_hz, 20.0);
  // Its roof is no longer the one it replaced, nor its sweeps: measured since on the real ones (sensors/hdl32e.json,
  // docs/design/realism.md), they turn clockwise and come deskewed.
  EXPECT_EQ(n.ego_body[0].max_m, Eigen::Vector3d(3.25, 0.88, 0.95));
  EXPECT_FALSE(n.counter_clockwise);
  EXPECT_TRUE(n.deskewed);
  EXPECT_FALSE(k.deskewed);  // KITTI's are not
}

TEST(Sensor, EveryBuiltInProfileHasItsDatasheetsBeamsAndNamesItsSource) {
  struct Expected {
    const char* name;
    int beams;
    double top_deg, bottom_deg;
  };
  const std::vector<Expected> expected = {{"hdl32e", 32, 10.67, -30.67}, {"hdl64e", 64, 2.0, -24.9},
                                          {"os1-128", 128, 22.5, -22.5}, {"os1-64", 64, 22.5, -22.5},
                                          {"vlp16", 16, 15.0, -15.0},    {"vlp32c", 32, 15.0, -25.0}};
  EXPECT_EQ(builtin_sensor_names().size(), expected.size());
  for (const Expected& e : expected) {
    const SensorModel s = sensor_by_name(e.name);
    EXPECT_EQ(s.name, e.name);
    EXPECT_FALSE(s.source.empty()) << e.name;
    EXPECT_EQ(s.num_beams(), e.beams) << e.name;
    EXPECT_NEAR(s.elevations_deg.front(), e.top_deg, 1e-9) << e.name;
    EXPECT_NEAR(s.elevations_deg.back(), e.bottom_deg, 1e-9) << e.name;
  }
  // Axes by mounting: KITTI's car carries its sensor x forward, nuScenes' LIDAR_TOP x to the right.
  EXPECT_EQ(sensor_by_name("hdl64e").axes_name(), "kitti");
  EXPECT_EQ(sensor_by_name("hdl32e").axes_name(), "nuscenes");
  SensorModel turned = sensor_by_name("hdl64e");
  turned.T_ego_sensor.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_EQ(turned.axes_name(), "other");
  const SensorModel v = sensor_by_name("vlp16");  // 2 deg apart
  for (int b = 1; b < 16; ++b) EXPECT_NEAR(v.elevations_deg[b - 1] - v.elevations_deg[b], 2.0, 1e-12);
}

TEST(Sensor, AProfileFileIsReadAndABadOneIsAClearError) {
  hdmnet::test::TempDir dir;
  const std::string good = R"({"name": "mine", "beams": {"uniform": {"top_deg": 10, "bottom_deg": -20, "count": 4}},
    "azimuth_columns": 900, "rotation_hz": 5, "rotation": "clockwise", "range_m": {"min": 0.5, "max": 60},
    "mounting": {"translation_m": [0, 0, 2], "rotation_wxyz": [1, 0, 0, 0]}})";
  const std::string path = dir.file("mine.json");
  hdmnet::test::write_bytes(path, good);
  const SensorModel s = sensor_by_name(path);
  EXPECT_EQ(s.name, "mine");
  EXPECT_EQ(s.elevations_deg, (std::vector<double>{10, 0, -10, -20}));
  EXPECT_EQ(s.beam_height_offsets_m, std::vector<double>(4, 0.0));
  EXPECT_FALSE(s.counter_clockwise);
  EXPECT_FALSE(s.deskewed);  // the default
  EXPECT_DOUBLE_EQ(s.sweep_duration_s(), 0.2);
  EXPECT_TRUE(s.ego_body.empty());
  auto error_of = [&](const std::string& text) {
    hdmnet::test::write_bytes(path, text);
    try {
      sensor_by_name(path);
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::string bad = good;
  bad.replace(bad.find("\"rotation_hz\""), 13, "\"rotation_Hz\"");
  EXPECT_NE(error_of(bad).find("unknown field 'rotation_Hz'"), std::string::npos) << error_of(bad);
  EXPECT_NE(error_of("{oops").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x"})").find("not a sensor profile"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.find("\"rotation\"")) + "\"rotation\": \"sideways\"}").find("rotation"),
            std::string::npos);
  hdmnet::test::write_bytes(path, good.substr(0, good.size() - 1) + R"(, "deskewed": true})");
  EXPECT_TRUE(sensor_by_name(path).deskewed);
  EXPECT_NE(error_of(good.substr(0, good.size() - 1) + R"(, "deskewed": "yes"})").find(path), std::string::npos);
  EXPECT_NE(error_of("{}").find(path), std::string::npos);  // the file is named
  EXPECT_THROW(sensor_by_name(dir.file("absent.json")), FileError);
}

TEST(Route, PiecesAreEvaluatedExactly) {
  // 10 m straight, a left quarter circle of radius 10, 10 m straight: ends at (20, 20) heading north.
  const Route r({0.0, 0.0}, 0.0, 5.0, {{10.0, 0.0}, {5.0 * M_PI, 0.1}, {10.0, 0.0}}, {{2.0, 100.0, 0.3}});
  EXPECT_NEAR(r.length_m(), 20.0 + 5.0 * M_PI, 1e-12);
  const RoutePoint mid = r.at(10.0 + 2.5 * M_PI);  // half way round the arc
  EXPECT_NEAR(mid.xy.x(), 10.0 + 10.0 * std::sin(M_PI / 4), 1e-9);
  EXPECT_NEAR(mid.xy.y(), 10.0 - 10.0 * std::cos(M_PI / 4), 1e-9);
  EXPECT_NEAR(mid.heading_rad, M_PI / 4, 1e-12);
  EXPECT_NEAR(mid.curvature_1pm, 0.1, 1e-12);
  const RoutePoint end = r.at(r.length_m());
  EXPECT_NEAR(end.xy.x(), 20.0, 1e-9);
  EXPECT_NEAR(end.xy.y(), 20.0, 1e-9);
  EXPECT_NEAR(end.heading_rad, M_PI / 2, 1e-12);
  EXPECT_NEAR(r.at(0.0).z_m, 5.0, 1e-12);
  // grade is dz/ds.
  const double s = 13.0, h = 1e-5;
  EXPECT_NEAR(r.at(s).grade, (r.at(s + h).z_m - r.at(s - h).z_m) / (2 * h), 1e-6);
}

TEST(Route, DrivesStayWithinSpeedAndAccelerationLimits) {
  const Route r({0.0, 0.0}, 0.0, 0.0, {{300.0, 0.0}, {20.0 * M_PI / 2, 1.0 / 20}, {1500.0, 0.0}}, {});
  DriveOptions o;
  Rng rng(3);
  const Drive d(r, 50.0, 120.0, o, rng);
  double prev_s = d.s_at(0.0), max_v = 0, min_v = 1e9;
  bool stopped = false;
  for (double t = 0.0; t <= 120.0; t += 0.05) {
    const double s = d.s_at(t), v = d.speed_at(t), a = d.accel_at(t);
    EXPECT_GE(s, prev_s - 1e-12);
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, o.max_speed_mps + 1e-9);
    EXPECT_LE(a, o.max_accel_mps2 + 1e-9);
    EXPECT_GE(a, -o.max_decel_mps2 - 1e-9);
    // In the curve (radius 20 m) the car is slower than sqrt(a_lat R).
    if (s > 305.0 && s < 300.0 + 10.0 * M_PI - 5.0) {
      EXPECT_LE(v, std::sqrt(o.max_lateral_accel_mps2 * 20.0) + 0.5);
    }
    max_v = std::max(max_v, v);
    min_v = std::min(min_v, v);
    stopped = stopped || v < 0.05;
    prev_s = s;
  }
  EXPECT_GT(max_v, 8.0);  // it accelerates
  EXPECT_LT(min_v, max_v - 3.0);
  // s(t) is the integral of v(t).
  double integral = 0.0;
  for (double t = 10.0; t < 20.0; t += 1e-3) integral += d.speed_at(t + 5e-4) * 1e-3;
  EXPECT_NEAR(d.s_at(20.0) - d.s_at(10.0), integral, 1e-3);
}

TEST(Scan, PointsLieOnTheBeamsOfTheElevationTable) {
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  const ScanResult r = simulate_scan(w, rc, s, sim::test::exact_effects(), t_ref, 11);
  ASSERT_GT(r.cloud.size(), 50000u);
  ASSERT_TRUE(r.cloud.has_ring());
  std::vector<int> per_beam(64, 0);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const int b = r.cloud.ring[i];
    const Eigen::Vector3d p = r.cloud.xyz[i].cast<double>() - Eigen::Vector3d(0, 0, s.beam_height_offsets_m[b]);
    const double el = std::atan2(p.z(), std::hypot(p.x(), p.y())) * 180.0 / M_PI;
    ASSERT_NEAR(el, s.elevations_deg[b], 2e-3) << "point " << i << " beam " << b;
    ++per_beam[b];
  }
  for (int b = 0; b < 64; ++b) EXPECT_GT(per_beam[b], 0) << b;
  // Stored ring by ring from the highest beam, each ring counter-clockwise from azimuth 0: the order the realism
  // statistics rely on to recover beams from files without a ring field.
  PointCloud no_ring = r.cloud;
  no_ring.ring.clear();
  const auto rec = recover_beams(no_ring, 64, s.elevations_deg);
  std::size_t same = 0;
  for (std::size_t i = 0; i < rec.size(); ++i) same += rec[i] == r.cloud.ring[i];
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(rec.size()), 0.99);
}

TEST(Scan, BeamsOfAScanNotStoredRingByRingComeFromTheElevationTable) {
  // A 32-beam sweep in random point order (as a nuScenes sweep written as x y z intensity may be): more ring
  // segments than beams, so each point goes to the beam of the nearest elevation; 1.33 deg apart, they all do.
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl32e_nuscenes();
  const ScanResult r = simulate_scan(w, rc, s, sim::test::exact_effects(), t_ref, 4);
  std::vector<std::size_t> order(r.cloud.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::mt19937 gen(3);
  std::shuffle(order.begin(), order.end(), gen);
  PointCloud shuffled;
  for (std::size_t i : order) shuffled.xyz.push_back(r.cloud.xyz[i]);
  const auto rec = recover_beams(shuffled, 32, s.elevations_deg);
  std::size_t same = 0;
  for (std::size_t k = 0; k < order.size(); ++k) same += rec[k] == r.cloud.ring[order[k]];
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(rec.size()), 0.99);
  EXPECT_THROW(recover_beams(shuffled, 32, {}), Error);  // nothing to match against
  // Column by column, as nuScenes stores its sweeps: the azimuth wraps once, so there are one or two segments.
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto az = [&](std::size_t i) {
      const double v = std::atan2(r.cloud.xyz[i].y(), r.cloud.xyz[i].x());
      return v < 0 ? v + 2.0 * M_PI : v;
    };
    return az(a) < az(b);
  });
  PointCloud by_column;
  for (std::size_t i : order) by_column.xyz.push_back(r.cloud.xyz[i]);
  const auto rec_col = recover_beams(by_column, 32, s.elevations_deg);
  same = 0;
  for (std::size_t k = 0; k < order.size(); ++k) same += rec_col[k] == r.cloud.ring[order[k]];
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(rec_col.size()), 0.99);
}

TEST(Scan, OnlySurfacesReturnNoSkyNoFartherThanMaxRange) {
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  const ScanResult r = simulate_scan(w, rc, s, sim::test::exact_effects(), t_ref, 5);
  EXPECT_GT(r.no_hit, 10000u);  // the beams above the walls and beyond the ground's edge see sky
  EXPECT_EQ(r.rays, static_cast<std::size_t>(64 * s.azimuth_columns));
  EXPECT_EQ(r.cloud.size() + r.no_hit + r.dropped + r.blocked_by_ego, r.rays);
  const double x_ref = w.drive.s_at(t_ref);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const Eigen::Vector3d p = r.T_world_sensor * r.cloud.xyz[i].cast<double>();
    const bool on_ground = std::abs(p.z()) < 1e-3 && std::abs(p.y()) <= 30.0 + 1e-3;
    const bool on_wall = std::abs(std::abs(p.x() - x_ref) - 20.0) < 1e-3;
    ASSERT_TRUE(on_ground || on_wall) << p.transpose();
    ASSERT_LE(r.cloud.xyz[i].norm(), s.max_range_m + 0.5);
  }
}

TEST(Scan, MotionDistortionShowsAsTheSeamBehindTheCar) {
  // At 10 m/s a 0.1 s sweep starts 0.5 m behind and ends 0.5 m ahead of the pose at its middle: the wall behind
  // the car appears 0.5 m nearer on the right (start of the counter-clockwise sweep) and 0.5 m farther on the
  // left (its end).
  // A clockwise sensor starts behind the car too, on the other side: the seam's sides swap. A deskewed sensor's
  // sweeps (nuScenes') show no seam, distortion or not.
  const double v = 10.0, t_ref = 2.0;
  const World w = sim::test::corridor_world(v, t_ref);
  RayCaster rc(w.static_mesh);
  for (bool ccw : {true, false})
    for (int mode = 0; mode < 3; ++mode) {
      const bool distortion = mode == 1;
      SensorModel s = hdl64e_kitti();
      s.counter_clockwise = ccw;
      s.deskewed = mode == 2;
      ScanEffects fx = sim::test::exact_effects();
      fx.motion_distortion = mode != 0;
      const ScanResult r = simulate_scan(w, rc, s, fx, t_ref, 9);
      double front = 0, left_rear = 0, right_rear = 0;
      int nf = 0, nl = 0, nr = 0;
      for (const auto& p : r.cloud.xyz) {
        if (p.z() < -1.0 || std::abs(p.y()) > 0.5) continue;
        if (p.x() > 10) front += p.x(), ++nf;
        if (p.x() < -10 && p.y() > 0) left_rear += p.x(), ++nl;
        if (p.x() < -10 && p.y() < 0) right_rear += p.x(), ++nr;
      }
      ASSERT_GT(nf, 20);
      ASSERT_GT(nl, 10);
      ASSERT_GT(nr, 10);
      const double shift = (distortion ? 0.5 * v * s.sweep_duration_s() : 0.0) * (ccw ? 1 : -1);
      EXPECT_NEAR(front / nf, 20.0, 0.02) << "mode " << mode << ", ccw " << ccw;
      EXPECT_NEAR(right_rear / nr, -20.0 + shift, 0.02) << "mode " << mode << ", ccw " << ccw;
      EXPECT_NEAR(left_rear / nl, -20.0 - shift, 0.02) << "mode " << mode << ", ccw " << ccw;
      // Where the beams met the road is a moving sensor's whenever the sensor moves: the lowest ring behind the car,
      // a circle in the frame each column fired from, is moved apart at the seam in a deskewed sweep (by the sweep's
      // travel, v T: its start from half of it behind, its end from half of it ahead), and only there.
      const int lowest = s.num_beams() - 1;
      double ring_left = 0, ring_right = 0;
      int rl = 0, rr = 0;
      for (std::size_t i = 0; i < r.cloud.size(); ++i) {
        const auto& p = r.cloud.xyz[i];
        if (r.cloud.ring[i] != lowest || p.x() > 0 || std::abs(p.y()) > 1.0) continue;
        if (p.y() > 0) ring_left += p.x(), ++rl;
        if (p.y() < 0) ring_right += p.x(), ++rr;
      }
      ASSERT_GT(rl, 5);
      ASSERT_GT(rr, 5);
      const double ring_step = s.deskewed ? v * s.sweep_duration_s() * (ccw ? 1 : -1) : 0.0;
      EXPECT_NEAR(ring_left / rl - ring_right / rr, ring_step, 0.05) << "mode " << mode << ", ccw " << ccw;
    }
}

TEST(Scan, RangeNoiseAndRandomDropout) {
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  ScanEffects fx = sim::test::exact_effects();
  fx.range_noise_m = 0.02;
  const ScanResult noisy = simulate_scan(w, rc, s, fx, t_ref, 21);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (const auto& p : noisy.cloud.xyz)
    if (p.x() > 10 && std::abs(p.y()) < 2.0 && std::abs(p.z()) < 1.0) {
      const double e = p.x() - 20.0;
      sum += e;
      sum2 += e * e;
      ++n;
    }
  ASSERT_GT(n, 200);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.005);
  EXPECT_NEAR(sd, 0.02, 0.004);

  const ScanResult all = simulate_scan(w, rc, s, sim::test::exact_effects(), t_ref, 21);
  fx = sim::test::exact_effects();
  fx.random_dropout = 0.5;
  const ScanResult half = simulate_scan(w, rc, s, fx, t_ref, 21);
  EXPECT_NEAR(static_cast<double>(half.cloud.size()) / static_cast<double>(all.cloud.size()), 0.5, 0.02);
}

TEST(Scan, ACalibrationErrorFiresEachBeamOffItsTableAngles) {
  // Beam b fires at (table elevation + de_b, column azimuth + da_b) and reports its range dr_b long, at the
  // table's angles. Oracle: the wall ahead is the plane x = x_w in the sensor frame (x_w from the exact scan), so
  // a ray from the beam's origin o along the fired direction d_f meets it at x_w / d_f.x, and the point must be
  // o + (x_w / d_f.x + dr_b) d_table.
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  const ScanResult exact = simulate_scan(w, rc, s, sim::test::exact_effects(), t_ref, 3);
  double x_w = 0.0;
  for (const auto& p : exact.cloud.xyz) x_w = std::max(x_w, static_cast<double>(p.x()));
  ScanEffects fx = sim::test::exact_effects();
  for (int b = 0; b < 64; ++b) {
    fx.beam_elevation_error_deg.push_back(0.3 * std::sin(b));
    fx.beam_azimuth_error_deg.push_back(0.5 * std::cos(b));
    fx.beam_range_error_m.push_back(0.05 * std::sin(2.0 * b));
  }
  const ScanResult r = simulate_scan(w, rc, s, fx, t_ref, 3);
  auto dir = [](double el_deg, double az) {
    const double el = el_deg * M_PI / 180.0;
    return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  };
  int checked = 0;
  double moved = 0.0;
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    const int b = r.cloud.ring[i];
    const Eigen::Vector3d o(0, 0, s.beam_height_offsets_m[b]), p = r.cloud.xyz[i].cast<double>();
    const double az = std::atan2(p.y() - o.y(), p.x() - o.x());
    if (s.elevations_deg[b] < -4.0 || p.x() < 10.0 || std::abs(az) > 0.5) continue;  // the wall ahead only
    const Eigen::Vector3d d_f =
        dir(s.elevations_deg[b] + fx.beam_elevation_error_deg[b], az + fx.beam_azimuth_error_deg[b] * M_PI / 180.0);
    const Eigen::Vector3d expected = o + (x_w / d_f.x() + fx.beam_range_error_m[b]) * dir(s.elevations_deg[b], az);
    ASSERT_LT((p - expected).norm(), 1e-4) << "beam " << b << ": " << p.transpose() << " vs " << expected.transpose();
    moved = std::max(moved, std::abs(p.x() - x_w));
    ++checked;
  }
  EXPECT_GT(checked, 5000);
  EXPECT_GT(moved, 0.04);  // the errors do move the wall's points off its plane
}

TEST(Scan, CalibrationErrorsAreDrawnPerUnitFromTheSeed) {
  ScanEffects a, b;
  draw_calibration_error(a, 20000, {0.1, 0.4, 0.03}, 42);
  draw_calibration_error(b, 20000, {0.1, 0.4, 0.03}, 42);
  EXPECT_EQ(a.beam_elevation_error_deg, b.beam_elevation_error_deg);
  EXPECT_EQ(a.beam_range_error_m, b.beam_range_error_m);
  const std::vector<std::pair<const std::vector<double>*, double>> drawn = {
      {&a.beam_elevation_error_deg, 0.1}, {&a.beam_azimuth_error_deg, 0.4}, {&a.beam_range_error_m, 0.03}};
  for (const auto& [v, sigma] : drawn) {
    ASSERT_EQ(v->size(), 20000u);
    double sum = 0.0, sum2 = 0.0;
    for (double e : *v) sum += e, sum2 += e * e;
    EXPECT_NEAR(sum / 20000.0, 0.0, 4.0 * sigma / std::sqrt(20000.0));
    EXPECT_NEAR(std::sqrt(sum2 / 20000.0), sigma, 0.03 * sigma);
  }
  draw_calibration_error(b, 64, {0.1, 0.4, 0.03}, 43);
  EXPECT_NE(b.beam_range_error_m.front(), a.beam_range_error_m.front());  // another unit
  draw_calibration_error(b, 64, {}, 43);                                  // an exact unit
  EXPECT_TRUE(b.beam_elevation_error_deg.empty() && b.beam_azimuth_error_deg.empty() && b.beam_range_error_m.empty());
  EXPECT_THROW(draw_calibration_error(b, 64, {-0.1, 0.0, 0.0}, 1), Error);
  // A table of the wrong length is an error, not a silent misread.
  const World w = sim::test::corridor_world(0.0, 2.0);
  RayCaster rc(w.static_mesh);
  ScanEffects fx = sim::test::exact_effects();
  fx.beam_range_error_m.assign(32, 0.0);
  EXPECT_THROW(simulate_scan(w, rc, hdl64e_kitti(), fx, 2.0, 1), Error);
}

TEST(Realism, SurfaceNoiseSeparatesNoiseAlongARingFromOffsetsBetweenRings) {
  // A wall at x = 10 m scanned by horizontal rings 5 cm apart: each ring's points lie off the wall by normal noise
  // of 1 cm around the ring's own offset, +2 or -2 cm alternating (a pattern no tilted plane absorbs). Expected:
  // noise along a ring 1 cm, offset between rings 2 cm (up to the plane fit and the sampling).
  PointCloud c;
  Rng rng(5);
  std::vector<double> offset;
  for (int ring = 0; ring < 40; ++ring) offset.push_back(ring % 2 ? 0.02 : -0.02);
  for (int ring = 0; ring < 40; ++ring)
    for (double y = -6.0; y <= 6.0; y += 0.02) {
      c.xyz.emplace_back(static_cast<float>(10.0 + offset[ring] + 0.01 * rng.normal()), static_cast<float>(y),
                         static_cast<float>(-1.0 + 0.05 * ring));
      c.ring.push_back(static_cast<uint16_t>(ring));
    }
  RealismOptions o;
  o.num_beams = 40;
  o.patch_stride = 7;
  const std::vector<double> elevations(40, 0.0);
  const ScanStats st = compute_scan_stats(c, elevations, o);
  ASSERT_GT(st.wall.patches, 500u);
  EXPECT_NEAR(st.wall.ring_noise_m, 0.01, 0.001);
  EXPECT_NEAR(st.wall.ring_offset_m, 0.02, 0.003);
  EXPECT_EQ(st.ground.patches, 0u);  // nothing below the ground height
  // Without the offsets, what is left between rings is the noise averaged over a ring's points.
  for (std::size_t i = 0; i < c.size(); ++i) c.xyz[i].x() -= static_cast<float>(offset[c.ring[i]]);
  const ScanStats flat = compute_scan_stats(c, elevations, o);
  EXPECT_NEAR(flat.wall.ring_noise_m, 0.01, 0.001);
  EXPECT_LT(flat.wall.ring_offset_m, 0.005);
}

TEST(Realism, PointsWithinTheMinimumRangeAreLeftOut) {
  // 300 points at the origin (rays without a return, as nuScenes files hold them) and 700 on a ring at 12 m:
  // counted by hand, the origin's points are 30% of the scan and all of its 0-5 m bin until they are left out.
  PointCloud c;
  for (int i = 0; i < 300; ++i) c.xyz.emplace_back(0.0f, 0.0f, 0.0f);
  for (int i = 0; i < 700; ++i) {
    const double a = 2.0 * M_PI * i / 700.0;
    c.xyz.emplace_back(static_cast<float>(12.0 * std::cos(a)), static_cast<float>(12.0 * std::sin(a)), 0.0f);
  }
  RealismOptions o;
  o.num_beams = 1;
  const std::vector<double> elevations = {0.0};
  const ScanStats all = compute_scan_stats(c, elevations, o);
  EXPECT_EQ(all.points, 1000u);
  EXPECT_NEAR(all.range_share[0], 0.3, 1e-12);
  EXPECT_NEAR(all.range_share[2], 0.7, 1e-12);
  o.min_range_m = 1.0;
  const ScanStats far = compute_scan_stats(c, elevations, o);
  EXPECT_EQ(far.points, 700u);
  EXPECT_NEAR(far.range_share[0], 0.0, 1e-12);
  EXPECT_NEAR(far.range_share[2], 1.0, 1e-12);
  EXPECT_NEAR(far.min_range_m, 12.0, 1e-5);
}

namespace {
// A sweep of sensor `s` in the corridor world with the ego body hiding what it hides and nothing else.
ScanResult scan_with_ego_body(const SensorModel& s) {
  const double t_ref = 2.0;
  const World w = sim::test::corridor_world(0.0, t_ref);
  RayCaster rc(w.static_mesh);
  ScanEffects fx = sim::test::exact_effects();
  fx.self_occlusion = true;
  return simulate_scan(w, rc, s, fx, t_ref, 2);
}
}  // namespace

TEST(Scan, TheEgoVehicleHidesTheLowestBeamsPartly) {
  const SensorModel s = hdl64e_kitti();
  const ScanResult r = scan_with_ego_body(s);
  EXPECT_GT(r.blocked_by_ego, 0u);
  std::vector<int> per_beam(64, 0);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    ++per_beam[r.cloud.ring[i]];
    EXPECT_GE(r.cloud.xyz[i].norm(), s.min_range_m);
  }
  // The real KITTI scans lose ~40% of the lowest ring and nothing above -18 deg (docs/design/realism.md).
  const double lowest = static_cast<double>(per_beam[63]) / s.azimuth_columns;
  EXPECT_GT(lowest, 0.5);
  EXPECT_LT(lowest, 0.75);
  EXPECT_EQ(per_beam[40], s.azimuth_columns);
}

TEST(Scan, TheNuScenesCarHidesTheLowestBeamsAheadAndBehindOnly) {
  // The HDL-32E 0.35 m over a roof 1 m wide, 0.89 m over a body 1.76 m wide and 4.1 m long: by hand, the lowest
  // beam (-30.67 deg) has dropped 0.30 m where it passes the roof's edge to the side and 0.52 m at the body's, so
  // it clears both sideways, while ahead and behind it meets the body (its top 1.5 m from the sensor in every
  // direction). The -12 deg beam clears the roof (1.65 m out) and the body (4.2 m) in every direction. The real
  // sweeps: 21% of the lowest ring returns beyond 3 m, all of the -12 deg ring (docs/design/realism.md).
  const SensorModel s = hdl32e_nuscenes();
  const ScanResult r = scan_with_ego_body(s);
  std::vector<int> per_beam(32, 0);
  for (std::size_t i = 0; i < r.cloud.size(); ++i) ++per_beam[r.cloud.ring[i]];
  const double lowest = static_cast<double>(per_beam[31]) / s.azimuth_columns;
  EXPECT_GT(lowest, 0.15);
  EXPECT_LT(lowest, 0.5);
  EXPECT_EQ(per_beam[17], s.azimuth_columns);
}

TEST(Scan, MovingCarsAppearOnlyWithAgents) {
  WorldOptions o;
  o.type = SceneType::kHighway;
  o.duration_s = 8.0;
  const World w = generate_world(o, 42);
  ASSERT_FALSE(w.agents.empty());
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  ScanEffects fx;
  std::size_t dynamic_points = 0;
  for (double t : {2.0, 4.0, 6.0}) {
    const ScanResult r = simulate_scan(w, rc, s, fx, t, 1);
    for (uint8_t d : r.labels.dynamic) dynamic_points += d;
  }
  EXPECT_GT(dynamic_points, 0u);
  fx.moving_agents = false;
  const ScanResult r = simulate_scan(w, rc, s, fx, 4.0, 1);
  for (uint8_t d : r.labels.dynamic) EXPECT_EQ(d, 0);
}

class ScanPointCount : public ::testing::TestWithParam<SceneType> {};

TEST_P(ScanPointCount, A64BeamScanHasAbout120kPoints) {
  WorldOptions o;
  o.type = GetParam();
  o.duration_s = 12.0;
  const World w = generate_world(o, 100 + static_cast<uint64_t>(GetParam()));
  RayCaster rc(w.static_mesh);
  const SensorModel s = hdl64e_kitti();
  for (double t : {1.0, 9.0}) {
    const ScanResult r = simulate_scan(w, rc, s, ScanEffects{}, t, 3);
    EXPECT_GE(r.cloud.size(), 100000u) << scene_type_name(GetParam()) << " at t = " << t;
    EXPECT_LE(r.cloud.size(), 130000u) << scene_type_name(GetParam()) << " at t = " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(SceneTypes, ScanPointCount,
                         ::testing::Values(SceneType::kUrban, SceneType::kResidential, SceneType::kHighway,
                                           SceneType::kRural, SceneType::kTown),
                         [](const auto& info) { return std::string(scene_type_name(info.param)); });
