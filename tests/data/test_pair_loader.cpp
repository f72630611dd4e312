// The dataset loader: preprocessing applied, deterministic order whatever the threads, shuffling per epoch,
// sharding by rank, errors delivered in order.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "hdmnet/core/error.h"
#include "hdmnet/core/io.h"
#include "hdmnet/core/kitti.h"
#include "hdmnet/core/random.h"
#include "hdmnet/data/dataset.h"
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
    write_point_cloud((root / "sequences/00/velodyne" / (frame_name(f) + ".bin")).string(), c);
    Transform T = Transform::Identity();
    T.translation() = Eigen::Vector3d(0, 0, f * 0.8);
    poses.push_back(T);
  }
  write_kitti_poses((root / "poses/00.txt").string(), poses);
  KittiCalib calib;
  write_kitti_calib((root / "sequences/00/calib.txt").string(), calib);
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
  fs::remove(pairs[4].target_path);                 // frame 6: only pair 4 uses it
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
