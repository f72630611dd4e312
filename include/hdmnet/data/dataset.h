// One dataset interface for training and evaluation: a list of ScanPair (KITTI from poses or HRegNet lists,
// nuScenes from its tables or lists) and a loader that yields preprocessed (source, target, T_target_source, id)
// samples with multithreaded, memory-bounded prefetch, in a deterministic order for a seed, sharded by rank.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/io/io.h"

namespace hdmnet {

enum class DatasetFormat { kKitti, kNuscenes };
DatasetFormat parse_dataset_format(const std::string& name);  ///< "kitti" or "nuscenes"

struct DatasetSpec {
  DatasetFormat format = DatasetFormat::kKitti;
  std::string root;
  std::vector<int> sequences;  ///< KITTI: the sequences (e.g. kitti_split("test"))
  /// Optional HRegNet lists: KITTI: a folder of NN.txt; nuScenes: one list file. Empty: pairs from the poses
  /// (KITTI) or the tables (nuScenes).
  std::string pair_lists;
  int gap = 0;  ///< frames (KITTI) or key frames (nuScenes) apart; 0: 10 for KITTI, 2 for nuScenes
  /// 1..gap-1: pairs at every spacing from min_gap to gap, in that order (training on varied spacing: pairs that
  /// are always `gap` apart teach a network the motion between them as a prior). 0: the one spacing `gap`.
  int min_gap = 0;
  /// With min_gap: the share of the pairs at `gap` itself, which are listed several times to reach it (the longest
  /// spacing is the hardest, and the benchmark's). 0: each spacing once, so `gap` holds about 1 / (gap - min_gap + 1).
  double gap_share = 0;
  std::string nuscenes_version = "v1.0-trainval";
};

/// The pairs a spec names. Throws FileError for missing or malformed files (naming file and line). A pair listed
/// again for `gap_share` has its id suffixed with '#' and the copy's number, from 2 (ids stay unique; each copy
/// is sampled afresh).
std::vector<ScanPair> load_scan_pairs(const DatasetSpec& spec);

/// The sensor that simulated a spec's data: the "sensor" record of the description `hdmnet simulate` writes beside it
/// (simulation.json, or simulation_VERSION.json in the nuScenes layout), or null when the data was not simulated.
/// Throws FileError when the description exists but cannot be parsed.
nlohmann::json simulated_sensor(const DatasetSpec& spec);

/// The spacing `gap` a spec means (its default resolved: 10 frames for KITTI, 2 key frames for nuScenes).
int spacing_of(const DatasetSpec& spec);

/// The nominal share of a spec's pairs at its longest spacing: 1 without min_gap, else gap_share or, when that is 0,
/// 1 / (gap - min_gap + 1).
double longest_spacing_share(const DatasetSpec& spec);

/// The pairs followed by each pair the other way round (source and target swapped, T inverted, id + "-reverse"):
/// registration is used both ways, and pair lists run one way (../shared's real KITTI 00 lists run backwards).
std::vector<ScanPair> with_reversed_pairs(const std::vector<ScanPair>& pairs);

struct LoaderOptions {
  geometry::PreprocessOptions preprocess;  ///< its seed is replaced per pair and epoch (see pair_seed)
  io::ReadOptions read = {io::CloudFormat::kAuto, io::NonFinitePolicy::kDrop, false};
  int num_threads = 2;       ///< loading threads
  std::size_t prefetch = 8;  ///< at most this many samples loaded ahead of the consumer (memory bound)
  bool shuffle = false;      ///< a fresh permutation per epoch, from (seed, epoch)
  uint64_t seed = 0;
  int rank = 0, world_size = 1;  ///< sharding for distributed training: rank takes every world_size-th sample
  /// Keep each scan's voxelised cloud in memory, up to this many bytes in all (0 = off). Voxelisation is
  /// deterministic, so a cached sample equals an uncached one exactly; only the random sampling is redone per
  /// epoch. Reading and voxelising a 120k-point scan is most of a loader's work, and training reads every scan
  /// in every epoch.
  std::size_t cache_bytes = 0;
  /// Applied to both clouds of every sample, and conjugated into its ground truth (M T M^-1): scans of another
  /// mounting (nuScenes' LIDAR_TOP) delivered in the axes a network trains in (KITTI's). Identity: as read.
  Transform T_network_sensor = Transform::Identity();
};

struct PairSample {
  std::size_t pair_index = 0;  ///< index into the pair list
  std::string id;
  PointCloud source, target;
  Transform T_target_source = Transform::Identity();
};

/// The preprocessing seed of one cloud of one pair in one epoch (0 = source, 1 = target): a function of the
/// loader seed, not of thread timing.
uint64_t pair_seed(uint64_t seed, int epoch, std::size_t pair_index, int which);

/// Loads the samples of one epoch in a deterministic order (the same for every thread count), reading and
/// preprocessing up to `prefetch` samples ahead in `num_threads` threads. next() rethrows, in order, the error of
/// a sample that failed to load.
class PairLoader {
 public:
  PairLoader(std::vector<ScanPair> pairs, LoaderOptions options);
  ~PairLoader();
  PairLoader(const PairLoader&) = delete;
  PairLoader& operator=(const PairLoader&) = delete;

  /// The pair indices of `epoch` for this rank, in the order next() yields them: a permutation of all pairs
  /// (identity without shuffle), then every world_size-th from `rank`, padded by wrapping around so that every
  /// rank gets ceil(N / world_size) samples.
  std::vector<std::size_t> epoch_order(int epoch) const;
  /// Starts an epoch (stopping any unfinished one).
  /// `first_position` skips that many samples of the epoch's order (a resumed training run continues mid-epoch).
  void start_epoch(int epoch, std::size_t first_position = 0);
  /// The next sample of the epoch (epoch 0 when start_epoch was not called), or nothing at its end. Blocks while
  /// the sample is loading.
  std::optional<PairSample> next();
  std::size_t samples_per_epoch() const;
  const std::vector<ScanPair>& pairs() const { return pairs_; }

 private:
  void stop();
  void work();
  PairSample load(std::size_t position);
  /// The scan read and voxelised (from the cache when it holds it).
  std::shared_ptr<const PointCloud> voxelized(const std::string& path);

  std::vector<ScanPair> pairs_;
  LoaderOptions options_;
  int epoch_ = 0;
  bool started_ = false;
  std::vector<std::size_t> order_;
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::size_t next_claim_ = 0, next_yield_ = 0;
  struct Slot {
    std::optional<PairSample> sample;
    std::exception_ptr error;
  };
  std::map<std::size_t, Slot> ready_;
  std::mutex cache_mutex_;
  std::map<std::string, std::shared_ptr<const PointCloud>> cache_;
  std::size_t cached_bytes_ = 0;
};

}  // namespace hdmnet
