// Whole simulated datasets: worlds per sequence, sweeps per frame in parallel, written in the KITTI odometry
// layout (velodyne/*.bin, calib.txt with a Tr, cam0 poses) or the nuScenes layout (v1.0-* JSON tables and
// samples/LIDAR_TOP/*.pcd.bin), so that the dataset readers give the exact ground truth of every pair.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "hdmnet/io/kitti.h"
#include "hdmnet/sim/scan.h"
#include "hdmnet/sim/sensor.h"
#include "hdmnet/sim/world.h"

namespace hdmnet::sim {

enum class DatasetLayout { kKitti, kNuscenes };
DatasetLayout parse_layout(const std::string& name);  ///< "kitti" or "nuscenes"
const char* layout_name(DatasetLayout layout);

struct SimulateOptions {
  std::string out_dir;
  std::vector<int> sequences = {0};
  int frames = 200;  ///< KITTI layout: scans per sequence (10 Hz); nuScenes: keyframes (samples) per scene
  uint64_t seed = 7;
  std::string sensor = "hdl64e";  ///< a built-in sensor profile (sensor_by_name) or a profile file
  std::string scene = "mixed";    ///< urban, residential, highway, rural, town or mixed (one per sequence)
  int threads = 1;                ///< worker threads (0: all cores); the output does not depend on it
  DatasetLayout layout = DatasetLayout::kKitti;
  bool overwrite = false;  ///< replace the sequences / tables this run writes when DIR holds a dataset
  ScanEffects effects;
  /// Standard deviations of each sequence's per-beam calibration error (draw_calibration_error; one unit per
  /// sequence, drawn from its seed). Zero: an exactly calibrated scanner, the scans of before these options.
  CalibrationErrorSigmas calibration_error;
  WorldOptions world;  ///< density, radius; type and duration are set per sequence
  /// calib.txt whose Tr (and P0..P3) the KITTI layout uses; empty: the calibration of KITTI odometry
  /// sequence 00 (the real Tr velodyne -> cam0).
  std::string calib_path;
  std::string nuscenes_version = "v1.0-sim";  ///< the tables' folder name
  bool nuscenes_sweeps = false;               ///< also write the non-keyframe 20 Hz sweeps (sweeps/LIDAR_TOP)
};

struct SequenceSummary {
  int sequence = 0;
  SceneType scene = SceneType::kUrban;
  int scans = 0;
  double path_length_m = 0.0;
  double mean_points = 0.0;
  std::size_t triangles = 0;
};
struct SimulateSummary {
  std::vector<SequenceSummary> sequences;
  std::size_t scans = 0;
};

/// The seeds every sequence and frame draws from: derived from the master seed alone, so that a frame's content
/// does not depend on which thread simulates it or on the other sequences of the run.
uint64_t sequence_seed(uint64_t master_seed, int sequence);
uint64_t frame_seed(uint64_t sequence_seed, int frame);
/// The scene type of a sequence: `scene`, or for "mixed" one drawn from the sequence seed.
SceneType sequence_scene_type(const std::string& scene, uint64_t sequence_seed);

/// The calibration the KITTI layout writes by default (KITTI odometry sequence 00: P0..P3 and Tr).
io::KittiCalib default_kitti_calib();

/// True when `dir` already holds a dataset of either layout (sequences/, poses/, samples/ or a v1.0-* folder).
bool holds_dataset(const std::string& dir);

/// Simulates and writes the dataset. `progress(done, total)` is called (from worker threads, serialised) after
/// every scan. Throws hdmnet::Error when DIR already holds a dataset and overwrite is off, on invalid options,
/// and FileError when writing fails.
SimulateSummary simulate_dataset(const SimulateOptions& options,
                                 const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace hdmnet::sim
