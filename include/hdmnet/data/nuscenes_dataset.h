// The nuScenes layout (v1.0 JSON tables, samples/LIDAR_TOP/*.pcd.bin): LIDAR_TOP key frames of every scene in the
// order of the scene's sample chain, pairs (k, k + gap) within a scene (docs/reference/data_formats.md "Datasets"), and
// the public HRegNet nuScenes pair lists (scan paths relative to the dataset root).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet {

struct NuscenesLidarFrame {
  std::string sample_data_token;
  std::string sample_token;
  std::string filename;  ///< as in sample_data.json, relative to the root
  std::string path;      ///< root / filename
  int64_t timestamp_us = 0;
  Transform T_global_ego = Transform::Identity();  ///< ego_pose of this sample_data
  Transform T_ego_lidar = Transform::Identity();   ///< calibrated_sensor of this sample_data
  Transform T_global_lidar() const { return T_global_ego * T_ego_lidar; }
};

struct NuscenesScene {
  std::string token, name;
  std::vector<NuscenesLidarFrame> key_frames;  ///< ordered along first_sample_token -> next -> ...
};

struct NuscenesDataset {
  std::string root, version;
  std::vector<NuscenesScene> scenes;  ///< in the order of scene.json
};

/// Reads ROOT/VERSION/{sensor,calibrated_sensor,scene,sample,sample_data,ego_pose}.json. Only the rows of the
/// channel's key frames are kept while parsing (sample_data.json and ego_pose.json of v1.0-trainval are hundreds
/// of MB), so memory stays small. Throws FileError naming the table and the record (or the JSON line) on missing
/// files, malformed JSON, missing fields, broken sample chains or a sample without a key frame of the channel.
NuscenesDataset load_nuscenes(const std::string& root, const std::string& version,
                              const std::string& channel = "LIDAR_TOP");

/// T_target_source of two LIDAR_TOP frames: (T_global_ego(t) T_ego_lidar(t))^-1 T_global_ego(s) T_ego_lidar(s).
Transform nuscenes_relative_pose(const NuscenesLidarFrame& source, const NuscenesLidarFrame& target);

/// Pairs (k, k + gap) of key frames within each scene (gap 2: ~1 s apart), source k. With `check_files`, throws
/// FileError when a scan file is missing. Ids are "<scene name>/<k>-<k+gap>".
std::vector<ScanPair> nuscenes_pairs(const NuscenesDataset& dataset, int gap = 2, bool check_files = true);

/// Pairs from an HRegNet nuScenes list (`SRC_PATH DST_PATH` + 12 numbers, paths relative to `root`). Throws
/// FileError naming the list and line when a scan is missing. Ids are "<list stem>/<line>".
std::vector<ScanPair> nuscenes_pairs_from_list(const std::string& root, const std::string& list_path);

}  // namespace hdmnet
