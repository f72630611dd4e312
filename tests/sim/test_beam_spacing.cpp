// The beam spacing a raw scan shows (core/beam_spacing.h): against each built-in profile's own table, on simulated
// scans of every sensor, and on the real KITTI (64-beam) and nuScenes (32-beam) scans of ../shared.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "hdmnet/geometry/beam_spacing.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"
#include "hdmnet/sim/scan.h"
#include "hdmnet/sim/world.h"
#include "test_util.h"

using namespace hdmnet;
using namespace hdmnet::sim;
namespace fs = std::filesystem;

TEST(BeamSpacing, ATablesSpacingIsItsMedianGap) {
  // HDL-32E: 32 beams evenly over 41.34 deg; VLP-16: 2 deg; unsorted input is sorted.
  EXPECT_NEAR(geometry::beam_spacing_deg(sensor_by_name("hdl32e").elevations_deg), (10.67 + 30.67) / 31, 1e-9);
  EXPECT_NEAR(geometry::beam_spacing_deg(std::vector<double>{1.0, -3.0, 3.0, -1.0, 0.0, 2.0}), 1.0,
              1e-12);  // gaps 2, 1, 1, 1, 1
  EXPECT_TRUE(std::isnan(geometry::beam_spacing_deg(std::vector<double>{1.0})));
}

TEST(BeamSpacing, SimulatedScansShowTheirSensorsSpacing) {
  WorldOptions o;
  o.type = SceneType::kUrban;
  o.duration_s = 4.0;
  const World w = generate_world(o, 42);
  RayCaster rc(w.static_mesh);
  for (const std::string& name : builtin_sensor_names()) {
    const SensorModel s = sensor_by_name(name);
    const ScanResult r = simulate_scan(w, rc, s, ScanEffects{}, 2.0, 1);
    const double expected = geometry::beam_spacing_deg(s.elevations_deg);
    const double seen = geometry::beam_spacing_deg(r.cloud);
    EXPECT_NEAR(seen / expected, 1.0, 0.2) << name << ": " << seen << " deg, the table's " << expected;
  }
}

TEST(BeamSpacing, TooFewReturnsShowNoSpacing) {
  PointCloud few;
  for (int i = 0; i < 1000; ++i) few.xyz.emplace_back(10.0f, 0.01f * static_cast<float>(i), 0.0f);
  EXPECT_TRUE(std::isnan(geometry::beam_spacing_deg(few)));
  EXPECT_TRUE(std::isnan(geometry::beam_spacing_deg(PointCloud{})));
}

TEST(BeamSpacing, RealScansTellA64BeamSensorFromA32BeamOne) {
  HDMNET_REQUIRE_SHARED(shared);
  const double kitti = geometry::beam_spacing_deg(
      io::read_point_cloud((fs::path(shared) / "data/kitti00/sequences/00/velodyne/000000.bin").string()));
  const double nuscenes = geometry::beam_spacing_deg(
      io::read_point_cloud((fs::path(shared) / "data/nuscenes_lidar_top/sequences/91/velodyne/000000.bin").string()));
  // The HDL-64E's beams are 1/3 and about 1/2 deg apart (upper and lower block), the HDL-32E's 1.33 deg.
  EXPECT_GT(kitti, 0.3);
  EXPECT_LT(kitti, 0.6);
  EXPECT_NEAR(nuscenes, (10.67 + 30.67) / 31, 0.15);
  std::printf("beam spacing: real KITTI %.3f deg, real nuScenes %.3f deg\n", kitti, nuscenes);
  const PointCloud raw =
      io::read_point_cloud((fs::path(shared) / "data/kitti00/sequences/00/velodyne/000000.bin").string());
  // Voxelised as the network's input is, a scan keeps its beams (0.44 deg here).
  const double voxelised = geometry::beam_spacing_deg(voxel_downsample(raw, 0.3));
  EXPECT_GT(voxelised, 0.3);
  EXPECT_LT(voxelised, 0.6);
}
