#include <gtest/gtest.h>

#include <filesystem>

#include "hdmnet/core/error.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

TEST(KittiDataset, Splits) {
  EXPECT_EQ(kitti_split("test"), (std::vector<int>{8, 9, 10}));
  EXPECT_EQ(kitti_split("train").size(), 6u);
  EXPECT_THROW(kitti_split("bogus"), Error);
}

TEST(KittiDataset, PairsFromRealPosesMatchTheOfficialList) {
  HDMNET_REQUIRE_SHARED(shared);
  const std::string root = shared + "/data/kitti00";
  const auto from_poses = kitti_pairs_from_poses(root, {0}, 10);
  ASSERT_EQ(from_poses.size(), 1u);  // frames 0..10: only (0, 10)
  EXPECT_EQ(from_poses[0].id, "00/000000-000010");
  // Hand computation from the real files: T = Tr^-1 P_10^-1 P_0 Tr.
  const auto poses = io::read_kitti_poses(root + "/poses/00.txt");
  const Transform Tr = io::read_kitti_calib(root + "/sequences/00/calib.txt").T_cam0_velo;
  const Transform expected = Tr.inverse() * poses[10].inverse() * poses[0] * Tr;
  EXPECT_LT((from_poses[0].T_target_source.matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  // Moving forward ~8.6 m by the official poses (kitti00/README.md): frame 0 lies behind frame 10.
  EXPECT_NEAR(from_poses[0].T_target_source.translation().norm(), 8.6, 0.1);
  EXPECT_LT(from_poses[0].T_target_source.translation().x(), 0.0);

  const auto gap1 = kitti_pairs_from_poses(root, {0}, 1);
  EXPECT_EQ(gap1.size(), 10u);
}

TEST(KittiDataset, PairsFromLists) {
  HDMNET_REQUIRE_SHARED(shared);
  const std::string root = shared + "/data/kitti00";
  const auto pairs = kitti_pairs_from_lists(root, root + "/pairs_refined", {0});
  ASSERT_EQ(pairs.size(), 10u);
  EXPECT_TRUE(fs::exists(pairs[0].source_path));
  EXPECT_EQ(pairs[0].id, "00/000001-000000");
}

TEST(KittiDataset, MissingFramesAndFoldersAreClearErrors) {
  hdmnet::test::TempDir dir;
  EXPECT_THROW(load_kitti_sequence(dir.path().string(), 0), FileError);
  fs::create_directories(dir.path() / "sequences/00/velodyne");
  fs::create_directories(dir.path() / "poses");
  hdmnet::test::write_bytes(dir.file("poses/00.txt"), "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n");
  hdmnet::test::write_bytes(dir.file("sequences/00/calib.txt"), "Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  hdmnet::test::write_bytes(dir.file("sequences/00/velodyne/000000.bin"), std::string(16, '\0'));
  try {
    load_kitti_sequence(dir.path().string(), 0);
    FAIL() << "expected an error for the missing frame 1";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("000001.bin"), std::string::npos) << e.what();
  }
  fs::create_directories(dir.path() / "list");
  hdmnet::test::write_bytes(dir.file("list/00.txt"), "000000 000007 1 0 0 0 0 1 0 0 0 0 1 0\n");
  try {
    kitti_pairs_from_lists(dir.path().string(), dir.file("list"), {0});
    FAIL() << "expected an error for the missing frame 7";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("00.txt:1"), std::string::npos) << e.what();
  }
}
