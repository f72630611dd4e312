// The KITTI odometry layout (real or simulated): DIR/sequences/NN/velodyne/NNNNNN.bin, DIR/sequences/NN/calib.txt,
// DIR/poses/NN.txt. Pairs with ground truth either from the poses (docs/reference/data_formats.md "Datasets") or from
// HRegNet pair lists.
#pragma once

#include <string>
#include <vector>

#include "hdmnet/geometry/transform.h"

namespace hdmnet {

/// One registration problem: two scan files and the transform mapping source points into the target frame.
struct ScanPair {
  std::string id;  ///< stable and unique within a dataset, e.g. "08/000000-000010"
  std::string source_path;
  std::string target_path;
  Transform T_target_source = Transform::Identity();
};

/// The benchmark's split of KITTI odometry (docs/reference/data_formats.md "Datasets").
std::vector<int> kitti_split(const std::string& split);  ///< "train" 00-05, "val" 06-07, "test" 08-10

struct KittiSequence {
  int sequence = 0;
  std::string velodyne_dir;
  std::vector<Transform> T_world_cam0;            ///< poses/NN.txt, one per frame
  Transform T_cam0_velo = Transform::Identity();  ///< calib.txt Tr
  std::size_t num_frames() const { return T_world_cam0.size(); }
  std::string scan_path(int frame) const;
  /// T_velo(i) = Tr^-1 P_i Tr: the pose of scan `frame` in the velodyne frame of scan 0.
  Transform T_velo0_velo(int frame) const;
};

/// Loads poses and calib of one sequence and checks that every frame named by the poses has its scan file, and
/// that the velodyne folder holds no scans beyond the poses. Throws FileError naming the missing file (and the gap
/// in the frame numbers), the surplus scan or the malformed line.
KittiSequence load_kitti_sequence(const std::string& root, int sequence);

/// Pairs (i, i + gap) for every i with both frames present, source i and target i + gap, as HRegNet's lists
/// have them (T maps frame i's points into frame i + gap).
std::vector<ScanPair> kitti_pairs_from_poses(const std::string& root, const std::vector<int>& sequences, int gap = 10);

/// Pairs read from HRegNet-format lists PAIRS_DIR/NN.txt (frame numbers), scans from ROOT. Throws FileError when
/// the list names a frame whose scan is missing (naming list file and line).
std::vector<ScanPair> kitti_pairs_from_lists(const std::string& root, const std::string& pairs_dir,
                                             const std::vector<int>& sequences);

/// The 1-based line number of each entry that read_pair_list returns for `path` (it skips blank lines).
std::vector<int> pair_list_lines(const std::string& path);

}  // namespace hdmnet
