#include "hdmnet/data/dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/data/nuscenes_dataset.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/geometry/transform.h"

namespace hdmnet {

namespace fs = std::filesystem;

DatasetFormat parse_dataset_format(const std::string& name) {
  if (name == "kitti") return DatasetFormat::kKitti;
  if (name == "nuscenes") return DatasetFormat::kNuscenes;
  throw Error("unknown dataset format '" + name + "' (expected kitti or nuscenes)");
}

int spacing_of(const DatasetSpec& spec) {
  return spec.gap > 0 ? spec.gap : (spec.format == DatasetFormat::kKitti ? 10 : 2);
}

double longest_spacing_share(const DatasetSpec& spec) {
  if (spec.min_gap <= 0) return 1;
  return spec.gap_share > 0 ? spec.gap_share : 1.0 / (spacing_of(spec) - spec.min_gap + 1);
}

nlohmann::json simulated_sensor(const DatasetSpec& spec) {
  const std::string name =
      spec.format == DatasetFormat::kKitti ? "simulation.json" : "simulation_" + spec.nuscenes_version + ".json";
  const std::string path = (std::filesystem::path(spec.root) / name).string();
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.contains("sensor") ? j.at("sensor") : nlohmann::json();
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, std::string("not a simulation description: ") + e.what());
  }
}

std::vector<ScanPair> load_scan_pairs(const DatasetSpec& spec) {
  if (spec.root.empty()) throw Error("dataset: no root folder");
  const bool kitti = spec.format == DatasetFormat::kKitti;
  if (kitti && spec.sequences.empty()) throw Error("dataset " + spec.root + ": no KITTI sequences given");
  const int gap = spacing_of(spec);
  if (spec.min_gap < 0 || spec.min_gap >= gap)
    throw Error("dataset " + spec.root + ": the smallest spacing (" + std::to_string(spec.min_gap) +
                ") must be in 1.." + std::to_string(gap - 1) + ", below the spacing " + std::to_string(gap));
  if (!(spec.gap_share >= 0 && spec.gap_share < 1))
    throw Error("dataset " + spec.root + ": the share of pairs at the longest spacing must be in [0, 1), got " +
                std::to_string(spec.gap_share));
  if (spec.gap_share > 0 && spec.min_gap == 0)
    throw Error("dataset " + spec.root + ": a share of pairs at the longest spacing needs varied spacing (min_gap)");
  if (!spec.pair_lists.empty()) {
    if (spec.min_gap > 0)
      throw Error("dataset " + spec.root + ": pair lists fix their pairs; varied spacing needs pairs from the " +
                  (kitti ? "poses" : "tables"));
    return kitti ? kitti_pairs_from_lists(spec.root, spec.pair_lists, spec.sequences)
                 : nuscenes_pairs_from_list(spec.root, spec.pair_lists);
  }
  std::optional<NuscenesDataset> nuscenes;
  if (!kitti) nuscenes = load_nuscenes(spec.root, spec.nuscenes_version);
  auto at_spacing = [&](int g) {
    return kitti ? kitti_pairs_from_poses(spec.root, spec.sequences, g) : nuscenes_pairs(*nuscenes, g);
  };
  std::vector<ScanPair> pairs;
  for (int g = spec.min_gap > 0 ? spec.min_gap : gap; g < gap; ++g) {
    auto some = at_spacing(g);
    pairs.insert(pairs.end(), some.begin(), some.end());
  }
  const auto longest = at_spacing(gap);
  // Copies of the longest spacing's pairs: share s of the whole wants copies = s / (1 - s) * shorter / longest.
  std::size_t copies = 1;
  if (spec.gap_share > 0 && !longest.empty())
    copies = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(spec.gap_share / (1 - spec.gap_share) *
                                                                           static_cast<double>(pairs.size()) /
                                                                           static_cast<double>(longest.size()))));
  for (std::size_t c = 0; c < copies; ++c)
    for (ScanPair p : longest) {
      if (c > 0) p.id += "#" + std::to_string(c + 1);
      pairs.push_back(std::move(p));
    }
  return pairs;
}

std::vector<ScanPair> with_reversed_pairs(const std::vector<ScanPair>& pairs) {
  std::vector<ScanPair> out = pairs;
  for (const auto& p : pairs)
    out.push_back({p.id + "-reverse", p.target_path, p.source_path, p.T_target_source.inverse()});
  return out;
}

uint64_t pair_seed(uint64_t seed, int epoch, std::size_t pair_index, int which) {
  uint64_t x = seed ^ 0x9E3779B97F4A7C15ull * (static_cast<uint64_t>(epoch) + 1);
  x ^= (static_cast<uint64_t>(pair_index) << 1) | static_cast<uint64_t>(which & 1);
  // splitmix64 finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

PairLoader::PairLoader(std::vector<ScanPair> pairs, LoaderOptions options)
    : pairs_(std::move(pairs)), options_(std::move(options)) {
  if (options_.num_threads < 1)
    throw Error("PairLoader: num_threads must be >= 1, got " + std::to_string(options_.num_threads));
  if (options_.prefetch < 1) throw Error("PairLoader: prefetch must be >= 1");
  if (options_.world_size < 1 || options_.rank < 0 || options_.rank >= options_.world_size)
    throw Error("PairLoader: need 0 <= rank < world_size, got rank " + std::to_string(options_.rank) + " of " +
                std::to_string(options_.world_size));
}

PairLoader::~PairLoader() { stop(); }

std::size_t PairLoader::samples_per_epoch() const {
  const std::size_t n = pairs_.size(), w = static_cast<std::size_t>(options_.world_size);
  return (n + w - 1) / w;
}

std::vector<std::size_t> PairLoader::epoch_order(int epoch) const {
  const std::size_t n = pairs_.size();
  std::vector<std::size_t> perm(n);
  for (std::size_t i = 0; i < n; ++i) perm[i] = i;
  if (options_.shuffle) {
    Rng rng(pair_seed(options_.seed, epoch, 0x5EEDull, 0));
    for (std::size_t i = n; i > 1; --i) std::swap(perm[i - 1], perm[rng.uniform_index(i)]);
  }
  std::vector<std::size_t> order;
  if (n == 0) return order;
  const std::size_t per_rank = samples_per_epoch(), w = static_cast<std::size_t>(options_.world_size);
  for (std::size_t k = 0; k < per_rank; ++k)
    order.push_back(perm[(k * w + static_cast<std::size_t>(options_.rank)) % n]);
  return order;
}

void PairLoader::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

void PairLoader::start_epoch(int epoch, std::size_t first_position) {
  stop();
  epoch_ = epoch;
  started_ = true;
  order_ = epoch_order(epoch);
  ready_.clear();
  next_claim_ = next_yield_ = std::min(first_position, order_.size());
  stopping_ = false;
  for (int t = 0; t < options_.num_threads; ++t) threads_.emplace_back([this] { work(); });
}

std::shared_ptr<const PointCloud> PairLoader::voxelized(const std::string& path) {
  if (options_.cache_bytes > 0) {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (auto it = cache_.find(path); it != cache_.end()) return it->second;
  }
  PointCloud cloud = io::read_point_cloud(path, options_.read);
  if (options_.preprocess.voxel_size_m > 0) {
    try {
      cloud = voxel_downsample(cloud, options_.preprocess.voxel_size_m, options_.preprocess.voxel_mode);
    } catch (const Error& e) {
      throw FileError(path, std::string("preprocessing failed: ") + e.what());
    }
  }
  // The check prepare_pair makes: a cloud no registration can use is refused, naming its file, rather than trained on.
  if (const std::string problem = registrable_problem(cloud); !problem.empty())
    throw FileError(path, "cannot be registered: " + problem);
  auto shared = std::make_shared<const PointCloud>(std::move(cloud));
  if (options_.cache_bytes > 0) {
    const std::size_t bytes = shared->size() * (sizeof(Eigen::Vector3f) + (shared->has_intensity() ? 4 : 0) +
                                                (shared->has_ring() ? sizeof(shared->ring[0]) : 0));
    std::lock_guard<std::mutex> lock(cache_mutex_);
    if (cached_bytes_ + bytes <= options_.cache_bytes && cache_.emplace(path, shared).second) cached_bytes_ += bytes;
  }
  return shared;
}

PairSample PairLoader::load(std::size_t position) {
  const std::size_t index = order_[position];
  const ScanPair& p = pairs_[index];
  PairSample s;
  s.pair_index = index;
  s.id = p.id;
  s.T_target_source = p.T_target_source;
  for (int which = 0; which < 2; ++which) {
    const std::string& path = which == 0 ? p.source_path : p.target_path;
    const auto cloud = voxelized(path);
    // The same as preprocess(): voxel_downsample, then random_sample with this pair's seed.
    const std::size_t n = options_.preprocess.num_points;
    (which == 0 ? s.source : s.target) =
        n > 0 ? random_sample(*cloud, n, pair_seed(options_.seed, epoch_, index, which)) : *cloud;
  }
  const Transform& M = options_.T_network_sensor;
  if (!M.isApprox(Transform::Identity(), 1e-12)) {  // after sampling: the same points, fewer to turn
    s.source = transformed(s.source, M);
    s.target = transformed(s.target, M);
    s.T_target_source = M * s.T_target_source * M.inverse();
  }
  return s;
}

void PairLoader::work() {
  while (true) {
    std::size_t position;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Bounded prefetch: never more than `prefetch` samples between the consumer and the loaders.
      cv_.wait(lock, [&] {
        return stopping_ || next_claim_ >= order_.size() || next_claim_ < next_yield_ + options_.prefetch;
      });
      if (stopping_ || next_claim_ >= order_.size()) return;
      position = next_claim_++;
    }
    Slot slot;
    try {
      slot.sample = load(position);
    } catch (...) {
      slot.error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_[position] = std::move(slot);
    }
    cv_.notify_all();
  }
}

std::optional<PairSample> PairLoader::next() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!started_) {
    lock.unlock();
    start_epoch(0);
    lock.lock();
  }
  if (next_yield_ >= order_.size()) return std::nullopt;
  cv_.wait(lock, [&] { return ready_.count(next_yield_) > 0; });
  Slot slot = std::move(ready_[next_yield_]);
  ready_.erase(next_yield_);
  ++next_yield_;
  lock.unlock();
  cv_.notify_all();
  if (slot.error) std::rethrow_exception(slot.error);
  return std::move(slot.sample);
}

}  // namespace hdmnet
