// KITTI odometry text files: poses (3x4 per line), calib.txt (Tr), and HRegNet pair lists
// (docs/reference/data_formats.md).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::io {

/// poses/NN.txt: one 3x4 row-major cam0 pose (T_world_cam0) per line. Throws FileError naming the line.
std::vector<Transform> read_kitti_poses(const std::string& path);
void write_kitti_poses(const std::string& path, const std::vector<Transform>& poses);

/// sequences/NN/calib.txt: "KEY: v1 v2 ..." lines (P0..P3, Tr).
struct KittiCalib {
  std::map<std::string, std::vector<double>> entries;
  Transform T_cam0_velo = Transform::Identity();  ///< the Tr entry: maps velodyne points into cam0
};
/// Throws FileError when a line is malformed or Tr is missing / not 12 numbers / not a rigid transform.
KittiCalib read_kitti_calib(const std::string& path);
void write_kitti_calib(const std::string& path, const KittiCalib& calib);

/// Relative ground truth (docs/reference/data_formats.md "Datasets"): T_velo(i) = Tr^-1 P_i Tr,
/// T_dst_src = T_velo(dst)^-1 T_velo(src).
Transform kitti_relative_pose(const Transform& T_world_cam0_src, const Transform& T_world_cam0_dst,
                              const Transform& T_cam0_velo);

/// One line of an HRegNet pair list: `src dst r11 r12 r13 t1 r21 r22 r23 t2 r31 r32 r33 t3`.
/// src / dst are frame numbers (KITTI) or paths relative to the dataset root (nuScenes), kept as written.
struct PairEntry {
  std::string source;
  std::string target;
  Transform T_target_source = Transform::Identity();
};
/// Reads a pair list; blank lines are skipped; each line must have 14 fields with a valid rotation.
std::vector<PairEntry> read_pair_list(const std::string& path);
/// Writes atomically, 9 decimals for rotations and translations.
void write_pair_list(const std::string& path, const std::vector<PairEntry>& pairs);

/// "00-10" -> {0..10}; "08,09,10" -> {8,9,10}; mixtures "00-02,05". Throws Error on malformed input.
std::vector<int> parse_sequence_list(const std::string& text);
/// Zero-padded to two digits, as KITTI names sequences.
std::string sequence_name(int sequence);
/// Zero-padded to six digits, as KITTI names frames.
std::string frame_name(int frame);

}  // namespace hdmnet::io
