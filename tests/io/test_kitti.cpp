#include <gtest/gtest.h>

#include "hdmnet/core/error.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
using hdmnet::test::TempDir;
using hdmnet::test::write_bytes;

namespace {
std::string message_of(const std::function<void()>& f) { return hdmnet::test::error_message(f); }
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST(KittiPoses, ReadsHandWrittenLines) {
  TempDir dir;
  write_bytes(dir.file("00.txt"),
              "1 0 0 0 0 1 0 0 0 0 1 0\n"
              "\n"
              "0 -1 0 1.5 1 0 0 2.5 0 0 1 -0.5\n");
  const auto poses = io::read_kitti_poses(dir.file("00.txt"));
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_TRUE(poses[0].isApprox(Transform::Identity()));
  EXPECT_TRUE(poses[1].translation().isApprox(Eigen::Vector3d(1.5, 2.5, -0.5)));
  EXPECT_TRUE((poses[1].linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
}

TEST(KittiPoses, MalformedLinesNameFileAndLine) {
  TempDir dir;
  const std::string p = dir.file("bad.txt");
  write_bytes(p, "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  std::string m = message_of([&] { io::read_kitti_poses(p); });
  EXPECT_TRUE(contains(m, p + ":2")) << m;
  EXPECT_TRUE(contains(m, "12 numbers")) << m;

  write_bytes(p, "1 0 0 0 0 1 0 x 0 0 1 0\n");
  m = message_of([&] { io::read_kitti_poses(p); });
  EXPECT_TRUE(contains(m, p + ":1")) << m;
  EXPECT_TRUE(contains(m, "'x' is not a number")) << m;

  write_bytes(p, "2 0 0 0 0 1 0 0 0 0 1 0\n");  // not a rotation
  m = message_of([&] { io::read_kitti_poses(p); });
  EXPECT_TRUE(contains(m, "not a rotation")) << m;

  m = message_of([&] { io::read_kitti_poses(dir.file("missing.txt")); });
  EXPECT_TRUE(contains(m, "no such file")) << m;
}

TEST(KittiPoses, WriteReadRoundTrip) {
  TempDir dir;
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(0.3, -0.02, 0.01);
  T.translation() = Eigen::Vector3d(12.5, -3.25, 0.125);
  io::write_kitti_poses(dir.file("p.txt"), {Transform::Identity(), T});
  const auto back = io::read_kitti_poses(dir.file("p.txt"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(back[1].matrix().isApprox(T.matrix(), 1e-11));
}

TEST(KittiCalib, ReadsTrAndRejectsBadLines) {
  TempDir dir;
  const std::string p = dir.file("calib.txt");
  write_bytes(p,
              "P0: 7.1e+02 0 6.0e+02 0 0 7.1e+02 1.8e+02 0 0 0 1 0\n"
              "Tr: 0 -1 0 0.1 0 0 -1 0.2 1 0 0 0.3\n");
  const io::KittiCalib c = io::read_kitti_calib(p);
  EXPECT_EQ(c.entries.at("P0").size(), 12u);
  // Tr maps the velodyne x axis (forward) onto cam0 z (forward).
  EXPECT_TRUE((c.T_cam0_velo.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(c.T_cam0_velo.translation().isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));

  write_bytes(p, "P0: 1 2 3\n");
  EXPECT_TRUE(contains(message_of([&] { io::read_kitti_calib(p); }), "no 'Tr:' line"));
  write_bytes(p, "P0: 1 2 3\nTr: 1 0 0 0 0 1 0 0 0 0 1\n");
  const std::string m = message_of([&] { io::read_kitti_calib(p); });
  EXPECT_TRUE(contains(m, p + ":2")) << m;
  EXPECT_TRUE(contains(m, "Tr needs 12 numbers")) << m;
  write_bytes(p, "this line has no colon\n");
  EXPECT_TRUE(contains(message_of([&] { io::read_kitti_calib(p); }), p + ":1"));
}

TEST(KittiCalib, RoundTrip) {
  TempDir dir;
  io::KittiCalib c;
  c.entries["P0"] = {1, 2, 3};
  c.T_cam0_velo.linear() = geometry::rotation_from_ypr(-M_PI / 2, 0, -M_PI / 2);
  c.T_cam0_velo.translation() = Eigen::Vector3d(0.01, -0.05, -0.3);
  io::write_kitti_calib(dir.file("calib.txt"), c);
  const io::KittiCalib back = io::read_kitti_calib(dir.file("calib.txt"));
  EXPECT_TRUE(back.T_cam0_velo.matrix().isApprox(c.T_cam0_velo.matrix(), 1e-11));
  EXPECT_EQ(back.entries.at("P0"), c.entries.at("P0"));
}

TEST(KittiRelativePose, MatchesHandComposition) {
  // cam0 moves 2 m forward (its +z) from scan 0 to scan 1, and velodyne +x is cam0 +z: the origin of scan 1
  // (the source) lies 2 m ahead of scan 0 (the target), at velodyne (2, 0, 0).
  Transform Tr = Transform::Identity();
  Tr.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;  // velo x->cam z, velo y->-cam x, velo z->-cam y
  Transform P0 = Transform::Identity(), P1 = Transform::Identity();
  P1.translation() = Eigen::Vector3d(0, 0, 2);                  // cam0 moved 2 m along its z
  const Transform T_0_1 = io::kitti_relative_pose(P1, P0, Tr);  // source 1, target 0
  // A point at the source's origin sits 2 m ahead (velodyne +x) of the target's origin.
  EXPECT_TRUE((T_0_1 * Eigen::Vector3d::Zero()).isApprox(Eigen::Vector3d(2, 0, 0), 1e-12));
  EXPECT_TRUE(T_0_1.linear().isApprox(Eigen::Matrix3d::Identity()));
}

TEST(PairList, ReadsHRegNetLines) {
  TempDir dir;
  const std::string p = dir.file("08.txt");
  // The public lists end lines with a space; nuScenes lists hold paths.
  write_bytes(p,
              "000000 000010 1 0 0 -7.0 0 1 0 -0.1 0 0 1 -0.2 \n"
              "samples/a.pcd.bin samples/b.pcd.bin 0 -1 0 1 1 0 0 2 0 0 1 3\n");
  const auto pairs = io::read_pair_list(p);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].source, "000000");
  EXPECT_EQ(pairs[0].target, "000010");
  EXPECT_TRUE(pairs[0].T_target_source.translation().isApprox(Eigen::Vector3d(-7.0, -0.1, -0.2)));
  EXPECT_EQ(pairs[1].source, "samples/a.pcd.bin");
  EXPECT_TRUE((pairs[1].T_target_source * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(1, 3, 3)));
}

TEST(PairList, WriteReadRoundTripAndErrors) {
  TempDir dir;
  const std::string p = dir.file("pairs.txt");
  io::PairEntry e{"000001", "000000", Transform::Identity()};
  e.T_target_source.linear() = geometry::rotation_from_ypr(0.01, 0.002, -0.003);
  e.T_target_source.translation() = Eigen::Vector3d(0.685371134, 0.003864734, 0.013148604);
  io::write_pair_list(p, {e});
  const auto back = io::read_pair_list(p);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(back[0].T_target_source.matrix().isApprox(e.T_target_source.matrix(), 1e-8));

  write_bytes(p, "000000 000010 1 0 0 -7.0 0 1 0 -0.1 0 0 1\n");
  const std::string m = message_of([&] { io::read_pair_list(p); });
  EXPECT_TRUE(contains(m, p + ":1")) << m;
  EXPECT_TRUE(contains(m, "14 fields")) << m;
}

TEST(SequenceList, RangesAndLists) {
  EXPECT_EQ(io::parse_sequence_list("00-03"), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(io::parse_sequence_list("08,09,10"), (std::vector<int>{8, 9, 10}));
  EXPECT_EQ(io::parse_sequence_list("00-01,05"), (std::vector<int>{0, 1, 5}));
  EXPECT_THROW(io::parse_sequence_list("10-08"), Error);
  EXPECT_THROW(io::parse_sequence_list("a"), Error);
  EXPECT_THROW(io::parse_sequence_list(""), Error);
  EXPECT_EQ(io::sequence_name(8), "08");
  EXPECT_EQ(io::frame_name(42), "000042");
}
