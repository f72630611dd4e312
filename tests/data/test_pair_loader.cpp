// The dataset loader: preprocessing applied, deterministic order whatever the threads, shuffling per epoch,
// sharding by rank, errors delivered in order.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

namespace {

// A KITTI-layout sequence of `frames` random clouds (2000-3000 points each).
std::vector<ScanPair> make_dataset(const fs::path& root, int frames) {
  fs::create_directories(root / "sequences/00/velodyne");
  fs::create_directories(root / "poses");
  std::vector<Transform> poses;
  Rng rng(5);
  for (int f = 0; f < frames; ++f) {
    PointCloud c;
    const int n = 2000 + static_cast<int>(rng.uniform_index(1000));
    for (int i = 0; i < n; ++i) {
      c.xyz.emplace_back(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-2, 3));
      c.intensity.push_back(static_cast<float>(rng.uniform01()));
    }
    io::write_point_cloud((root / "sequences/00/velodyne" / (io::frame_name(f) + ".bin")).string(), c);
    Transform T = Transform::Identity();
    T.translation() = Eigen::Vector3d(0, 0, f * 0.8);
    poses.push_back(T);
  }
  io::write_kitti_poses((root / "poses/00.txt").string(), poses);
  io::KittiCalib calib;
  io::write_kitti_calib((root / "sequences/00/calib.txt").string(), calib);
  DatasetSpec spec;
  spec.root = root.string();
  spec.sequences = {0};
  spec.gap = 2;
  return load_scan_pairs(spec);
}

std::vector<PairSample> drain(PairLoader& loader, int epoch) {
  loader.start_epoch(epoch);
  std::vector<PairSample> out;
  while (auto s = loader.next()) out.push_back(std::move(*s));
  return out;
}

bool same_points(const PointCloud& a, const PointCloud& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a.xyz[i] != b.xyz[i]) return false;
  return true;
}

}  // namespace

TEST(PairLoader, PreprocessesDeterministicallyWhateverTheThreads) {
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 14);
  ASSERT_EQ(pairs.size(), 12u);
  LoaderOptions o;
  o.preprocess.voxel_size_m = 0.5;
  o.preprocess.num_points = 512;
  o.seed = 9;
  o.num_threads = 1;
  PairLoader one(pairs, o);
  o.num_threads = 4;
  o.prefetch = 2;
  PairLoader four(pairs, o);
  const auto a = drain(one, 0), b = drain(four, 0);
  ASSERT_EQ(a.size(), 12u);
  ASSERT_EQ(b.size(), 12u);
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].pair_index, k);  // no shuffling: the list order
    EXPECT_EQ(a[k].id, pairs[k].id);
    EXPECT_EQ(b[k].id, a[k].id);
    EXPECT_EQ(a[k].source.size(), 512u);
    EXPECT_EQ(a[k].target.size(), 512u);
    EXPECT_TRUE(same_points(a[k].source, b[k].source)) << k;
    EXPECT_TRUE(same_points(a[k].target, b[k].target)) << k;
    EXPECT_TRUE(a[k].T_target_source.isApprox(pairs[k].T_target_source));
  }
  // The random sample changes with the epoch (seeded per pair and epoch), not between runs.
  const auto a1 = drain(one, 1);
  EXPECT_FALSE(same_points(a1[0].source, a[0].source));
  EXPECT_TRUE(same_points(drain(four, 1)[0].source, a1[0].source));
}

TEST(PairLoader, AMountingTurnsBothCloudsAndConjugatesTheTruth) {
  hdmnet::test::TempDir dir;
  auto pairs = make_dataset(dir.path(), 4);
  for (auto& p : pairs) p.T_target_source.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).matrix();
  LoaderOptions o;
  o.preprocess.voxel_size_m = 0.5;
  o.preprocess.num_points = 256;
  o.num_threads = 1;
  PairLoader plain(pairs, o);
  // nuScenes' LIDAR_TOP into KITTI's axes, by hand: x_kitti = y_sensor, y_kitti = -x_sensor.
  Transform M = Transform::Identity();
  M.linear() << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  M.translation() = Eigen::Vector3d(0.5, 0, 1.8);
  o.T_network_sensor = M;
  PairLoader mounted(pairs, o);
  const auto a = drain(plain, 0), b = drain(mounted, 0);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(b[k].source.size(), a[k].source.size());
    for (std::size_t i = 0; i < a[k].source.size(); ++i) {
      const Eigen::Vector3d p = a[k].source.xyz[i].cast<double>();
      const Eigen::Vector3d q = b[k].source.xyz[i].cast<double>();
      EXPECT_LT((q - Eigen::Vector3d(p.y() + 0.5, -p.x(), p.z() + 1.8)).norm(), 1e-4);
      // The truth moves the turned source where M puts the truly moved point.
      EXPECT_LT((b[k].T_target_source * q - M * (a[k].T_target_source * p)).norm(), 1e-4);
    }
    EXPECT_LT((b[k].target.xyz[0].cast<double>() - M * a[k].target.xyz[0].cast<double>()).norm(), 1e-4);
  }
}

TEST(PairLoader, ACloudNoRegistrationCanUseIsRefusedNamingItsFile) {
  // prepare_pair's check: a scan whose points lie on a line (a fence seen end on, a broken sensor) is not trained on.
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 3);
  PointCloud line;
  for (int i = 0; i < 500; ++i) line.xyz.emplace_back(0.1f * static_cast<float>(i), 0.0f, 0.0f);
  io::write_point_cloud(pairs.front().source_path, line);
  LoaderOptions o;
  o.preprocess.num_points = 64;
  o.num_threads = 1;
  o.shuffle = false;
  PairLoader loader(pairs, o);
  loader.start_epoch(0);
  try {
    (void)loader.next();
    FAIL() << "a degenerate cloud was loaded";
  } catch (const FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(pairs.front().source_path), std::string::npos) << what;
    EXPECT_NE(what.find("lie on a line"), std::string::npos) << what;
  }
}

TEST(PairLoader, ShufflesPerEpochAndShardsByRank) {
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 12);
  ASSERT_EQ(pairs.size(), 10u);
  LoaderOptions o;
  o.preprocess.num_points = 64;
  o.shuffle = true;
  o.seed = 3;
  PairLoader loader(pairs, o);
  const auto e0 = loader.epoch_order(0), e1 = loader.epoch_order(1);
  std::vector<std::size_t> sorted = e0;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t k = 0; k < sorted.size(); ++k) EXPECT_EQ(sorted[k], k);
  EXPECT_NE(e0, e1);
  EXPECT_EQ(PairLoader(pairs, o).epoch_order(1), e1);
  const auto got = drain(loader, 1);
  for (std::size_t k = 0; k < got.size(); ++k) EXPECT_EQ(got[k].pair_index, e1[k]);

  // Three ranks: ceil(10 / 3) = 4 each, together every pair (two repeated as padding).
  std::set<std::size_t> covered;
  for (int rank = 0; rank < 3; ++rank) {
    LoaderOptions r = o;
    r.rank = rank;
    r.world_size = 3;
    PairLoader shard(pairs, r);
    EXPECT_EQ(shard.samples_per_epoch(), 4u);
    const auto order = shard.epoch_order(2);
    EXPECT_EQ(order.size(), 4u);
    covered.insert(order.begin(), order.end());
  }
  EXPECT_EQ(covered.size(), 10u);
  LoaderOptions bad = o;
  bad.rank = 3;
  bad.world_size = 3;
  EXPECT_THROW(PairLoader(pairs, bad), Error);
}

TEST(PairLoader, DeliversALoadErrorInOrder) {
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 8);  // pairs (0, 2) ... (5, 7)
  fs::remove(pairs[4].target_path);                // frame 6: only pair 4 uses it
  LoaderOptions o;
  o.num_threads = 3;
  o.preprocess.num_points = 32;
  PairLoader loader(pairs, o);
  loader.start_epoch(0);
  for (int k = 0; k < 4; ++k) {
    const auto s = loader.next();
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->pair_index, static_cast<std::size_t>(k));
  }
  try {
    loader.next();
    FAIL() << "expected the missing scan";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), pairs[4].target_path);
  }
  const auto s = loader.next();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->pair_index, 5u);
}

TEST(PairLoader, VoxelCacheGivesExactlyTheUncachedSamples) {
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 10);
  LoaderOptions o;
  o.preprocess.voxel_size_m = 0.5;
  o.preprocess.num_points = 256;
  o.seed = 4;
  o.shuffle = true;
  o.num_threads = 2;
  o.cache_bytes = 64 << 20;
  PairLoader cached(pairs, o);
  LoaderOptions tiny = o;
  tiny.cache_bytes = 100000;  // holds only some of the scans: the rest are read again each time
  PairLoader partly(pairs, tiny);
  for (int epoch = 0; epoch < 3; ++epoch) {  // epochs 1 and 2 come from the cache
    const auto got = drain(cached, epoch), got_partly = drain(partly, epoch);
    ASSERT_EQ(got.size(), pairs.size());
    for (std::size_t k = 0; k < got.size(); ++k) {
      const ScanPair& p = pairs[got[k].pair_index];
      // The reference: the file read and preprocessed from scratch with the pair's seed.
      geometry::PreprocessOptions po = o.preprocess;
      po.seed = pair_seed(o.seed, epoch, got[k].pair_index, 0);
      EXPECT_TRUE(same_points(got[k].source, preprocess(io::read_point_cloud(p.source_path), po))) << epoch << " " << k;
      po.seed = pair_seed(o.seed, epoch, got[k].pair_index, 1);
      EXPECT_TRUE(same_points(got[k].target, preprocess(io::read_point_cloud(p.target_path), po))) << epoch << " " << k;
      EXPECT_TRUE(same_points(got_partly[k].source, got[k].source));
    }
  }
  // A scan removed after it was cached is still served from memory.
  fs::remove(pairs[0].source_path);
  EXPECT_EQ(drain(cached, 3).size(), pairs.size());
}

TEST(PairLoader, ReversedPairsSwapTheScansAndInvertTheTransform) {
  hdmnet::test::TempDir dir;
  const auto pairs = make_dataset(dir.path(), 5);  // pairs (0, 2), (1, 3), (2, 4)
  const auto both = with_reversed_pairs(pairs);
  ASSERT_EQ(both.size(), 2 * pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    EXPECT_EQ(both[k].id, pairs[k].id);
    const ScanPair& r = both[pairs.size() + k];
    EXPECT_EQ(r.id, pairs[k].id + "-reverse");
    EXPECT_EQ(r.source_path, pairs[k].target_path);
    EXPECT_EQ(r.target_path, pairs[k].source_path);
    // A point of the original source, mapped into the target and back by the reverse, is where it started.
    const Eigen::Vector3d p(3.0, -2.0, 1.0);
    EXPECT_LT((r.T_target_source * (pairs[k].T_target_source * p) - p).norm(), 1e-12);
    EXPECT_GT(pairs[k].T_target_source.translation().norm(), 1.0);  // the pairs move: the check is not vacuous
  }
}
