// Google Benchmark of the core's preprocessing and search on a KITTI-sized cloud (124k points).
// Uses the real scan 000000 when ../shared is present, else a random cloud of the same size.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "hdmnet/core/random.h"
#include "hdmnet/geometry/kabsch.h"
#include "hdmnet/geometry/knn.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"

using namespace hdmnet;

namespace {
const PointCloud& scan() {
  static const PointCloud cloud = [] {
    const std::string real = std::string(HDMNET_BENCH_SHARED_DIR) + "/data/kitti00/sequences/00/velodyne/000000.bin";
    if (std::filesystem::exists(real)) return io::read_point_cloud(real);
    Rng rng(1);
    PointCloud c;
    for (int i = 0; i < 124668; ++i) c.xyz.emplace_back(rng.uniform(-80, 80), rng.uniform(-80, 80), rng.uniform(-2, 3));
    return c;
  }();
  return cloud;
}
}  // namespace

static void BM_ReadKittiBin(benchmark::State& state) {
  const std::string real = std::string(HDMNET_BENCH_SHARED_DIR) + "/data/kitti00/sequences/00/velodyne/000000.bin";
  if (!std::filesystem::exists(real)) {
    state.SkipWithError("../shared absent");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(io::read_point_cloud(real));
}
BENCHMARK(BM_ReadKittiBin)->Unit(benchmark::kMillisecond);

static void BM_Voxel03(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(voxel_downsample(scan(), 0.3));
}
BENCHMARK(BM_Voxel03)->Unit(benchmark::kMillisecond);

static void BM_Preprocess16384(benchmark::State& state) {
  geometry::PreprocessOptions o;
  for (auto _ : state) benchmark::DoNotOptimize(preprocess(scan(), o));
}
BENCHMARK(BM_Preprocess16384)->Unit(benchmark::kMillisecond);

static void BM_KdTreeBuild(benchmark::State& state) {
  const PointCloud c = random_sample(scan(), 16384, 0);
  for (auto _ : state) {
    geometry::KdTree tree(c.xyz);
    benchmark::DoNotOptimize(tree.size());
  }
}
BENCHMARK(BM_KdTreeBuild)->Unit(benchmark::kMillisecond);

// Layer-1 grouping of the network: 1024 queries x k = 64 in a 16384-point cloud.
static void BM_Knn1024x64(benchmark::State& state) {
  const PointCloud c = random_sample(scan(), 16384, 0);
  const geometry::KdTree tree(c.xyz);
  const PointCloud q = random_sample(c, 1024, 1);
  std::vector<uint32_t> idx;
  std::vector<float> d;
  for (auto _ : state) tree.knn_batch(q.xyz, 64, idx, d, static_cast<int>(state.range(0)));
}
BENCHMARK(BM_Knn1024x64)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

static void BM_Kabsch256(benchmark::State& state) {
  Rng rng(2);
  std::vector<Eigen::Vector3d> x, y;
  std::vector<double> w;
  for (int i = 0; i < 256; ++i) {
    x.emplace_back(rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(-2, 2));
    y.push_back(x.back() + Eigen::Vector3d(1, 0, 0));
    w.push_back(rng.uniform01());
  }
  for (auto _ : state) benchmark::DoNotOptimize(geometry::weighted_kabsch(x, y, w));
}
BENCHMARK(BM_Kabsch256)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
