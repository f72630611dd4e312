// The nuScenes tables of a simulated LIDAR_TOP dataset (private to hdmnet_sim).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::sim::detail {

struct NuscenesSweep {
  int64_t timestamp_us = 0;
  std::string filename;  ///< relative to the dataset root, e.g. samples/LIDAR_TOP/...pcd.bin
  bool key_frame = false;
  Transform T_global_ego = Transform::Identity();
};

struct NuscenesScene {
  std::string name;  ///< scene-0007
  std::string description;
  std::string log_name;  ///< logfile of its log record
  std::string location;
  Transform T_ego_lidar = Transform::Identity();
  std::vector<NuscenesSweep> sweeps;  ///< in time order; the key frames become the scene's samples
};

/// A 32-hex-digit token, deterministic in (seed, kind, a, b).
std::string nuscenes_token(uint64_t seed, const std::string& kind, int64_t a, int64_t b = 0);

/// Writes DIR/<version>/{log,sensor,calibrated_sensor,scene,sample,sample_data,ego_pose}.json atomically.
void write_nuscenes_tables(const std::string& dir, const std::string& version, uint64_t seed,
                           const std::vector<NuscenesScene>& scenes);

}  // namespace hdmnet::sim::detail
