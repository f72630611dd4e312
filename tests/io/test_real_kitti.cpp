// The real KITTI 00 scans in ../shared/data/kitti00: the readers on real bytes, and our ground-truth formula
// (docs/reference/data_formats.md "Datasets") against the pair list that was built independently from the official
// poses.
#include <gtest/gtest.h>

#include <filesystem>

#include "hdmnet/geometry/metrics.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

TEST(RealKitti, ScansHaveTheirByteCountsOfPoints) {
  HDMNET_REQUIRE_SHARED(shared);
  const fs::path velo = fs::path(shared) / "data/kitti00/sequences/00/velodyne";
  int files = 0;
  for (int frame = 0; frame <= 10; ++frame) {
    const fs::path p = velo / (io::frame_name(frame) + ".bin");
    const PointCloud c = io::read_point_cloud(p.string());
    EXPECT_EQ(c.size() * 16, fs::file_size(p)) << p;
    EXPECT_GT(c.size(), 120000u);
    ASSERT_TRUE(c.has_intensity());
    EXPECT_FALSE(c.has_ring());
    const geometry::Bounds b = compute_bounds(c);
    EXPECT_LT(b.max.cwiseAbs().maxCoeff(), 130.f);  // HDL-64E range (below-ground multipath returns exist)
    for (float r : c.intensity) ASSERT_TRUE(r >= 0.f && r <= 1.f);
    ++files;
  }
  EXPECT_EQ(files, 11);
  EXPECT_EQ(io::read_point_cloud((velo / "000000.bin").string()).size(), 124668u);
}

TEST(RealKitti, OfficialPairsEqualOurGroundTruthFromPosesAndCalib) {
  HDMNET_REQUIRE_SHARED(shared);
  const fs::path root = fs::path(shared) / "data/kitti00";
  const auto poses = io::read_kitti_poses((root / "poses/00.txt").string());
  ASSERT_EQ(poses.size(), 11u);
  const io::KittiCalib calib = io::read_kitti_calib((root / "sequences/00/calib.txt").string());
  const auto pairs = io::read_pair_list((root / "pairs_official/00.txt").string());
  ASSERT_EQ(pairs.size(), 10u);
  for (const auto& p : pairs) {  // the list carries 9 decimals: agreement to 1e-5 m
    const Transform T =
        io::kitti_relative_pose(poses[std::stoul(p.source)], poses[std::stoul(p.target)], calib.T_cam0_velo);
    EXPECT_LT(geometry::rte_m(T, p.T_target_source), 1e-5) << p.source << " -> " << p.target;
    EXPECT_LT(geometry::rre_deg(T, p.T_target_source), 1e-5) << p.source << " -> " << p.target;
  }
  // The refined list holds the same pairs, decimetres from the official poses (see kitti00/README.md).
  const auto refined = io::read_pair_list((root / "pairs_refined/00.txt").string());
  ASSERT_EQ(refined.size(), pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_EQ(refined[i].source, pairs[i].source);
    EXPECT_LT(geometry::rte_m(refined[i].T_target_source, pairs[i].T_target_source), 1.5);
  }
}

TEST(RealKitti, PublicBenchmarkListsParse) {
  HDMNET_REQUIRE_SHARED(shared);
  const fs::path lists = fs::path(shared) / "data/hregnet_lists";
  std::size_t test_pairs = 0;
  for (int s : io::parse_sequence_list("08-10"))
    test_pairs += io::read_pair_list((lists / "kitti" / (io::sequence_name(s) + ".txt")).string()).size();
  EXPECT_EQ(test_pairs, 6833u);  // the benchmark's KITTI test split (docs/reference/data_formats.md "Datasets")
  EXPECT_EQ(io::read_pair_list((lists / "nuscenes/test.txt").string()).size(), 5708u);
}
