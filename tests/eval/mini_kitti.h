// A small synthetic dataset in the KITTI layout, for the evaluation tests.
#pragma once

#include <filesystem>

#include "classical/synthetic_scene.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

namespace hdmnet::test {

// Sequence 00 of 7 frames: the synthetic scene seen from a sensor moving 1.5 m per frame along x with a slight
// turn; Tr = identity, so the velodyne poses are the cam0 poses. Pairs (i, i+2) from the poses: 5 pairs.
struct MiniKitti {
  TempDir dir;
  std::vector<Transform> poses;
  MiniKitti() {
    namespace fs = std::filesystem;
    const fs::path seq = dir.path() / "sequences" / "00";
    fs::create_directories(seq / "velodyne");
    fs::create_directories(dir.path() / "poses");
    io::KittiCalib calib;
    calib.entries["Tr"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
    calib.T_cam0_velo = Transform::Identity();
    io::write_kitti_calib((seq / "calib.txt").string(), calib);
    for (int i = 0; i < 7; ++i) {
      poses.push_back(make_transform(2.0 * i, 0, 0, 1.5 * i, 0.2 * i, 0));
      const PointCloud world = structured_scene(50 + static_cast<uint64_t>(i));
      io::write_point_cloud((seq / "velodyne" / (io::frame_name(i) + ".bin")).string(),
                            transformed(world, poses[i].inverse()));
    }
    io::write_kitti_poses((dir.path() / "poses" / "00.txt").string(), poses);
  }
  std::string root() const { return dir.path().string(); }
};

inline MiniKitti& mini() {
  static MiniKitti m;  // built once: writing 7 scans takes a moment
  return m;
}

}  // namespace hdmnet::test
