// Google Benchmark of the network's ops and of the whole forward pass at the paper preset (16384 points per cloud,
// batch 1), with the analytic MAC count of its 1x1-conv MLPs beside the time; and the shipped model's forward pass,
// part by part.
// Threads: HDMNET_THREADS (default: all cores). Allocations are kept for reuse (mallopt) as in `hdmnet`.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <torch/torch.h>

#include <torch/csrc/autograd/profiler_legacy.h>

#include <filesystem>
#include <map>
#include <thread>

#include "hdmnet/core/timing.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/hdmnet.h"
#include "hdmnet/model/ops/kabsch.h"
#include "hdmnet/model/ops/knn.h"
#include "hdmnet/model/ops/sampling.h"

using namespace hdmnet;
using namespace hdmnet::model;

namespace {

const std::string kScan = std::string(HDMNET_BENCH_SHARED_DIR) + "/data/kitti00/sequences/00/velodyne/000000.bin";
const std::string kScan2 = std::string(HDMNET_BENCH_SHARED_DIR) + "/data/kitti00/sequences/00/velodyne/000005.bin";

// A scan prepared as the network takes it (0.3 m voxels, n points sampled with `sampling_seed`), as [1, n, 3]; without
// ../shared a random cloud of that size drawn from `seed`.
torch::Tensor cloud_tensor(const std::string& path, uint64_t seed, int64_t n = 16384, uint64_t sampling_seed = 0) {
  if (!std::filesystem::exists(path)) {
    torch::manual_seed(seed);
    return torch::randn({1, n, 3}) * torch::tensor({30.f, 30.f, 2.f});
  }
  geometry::PreprocessOptions p;
  p.num_points = static_cast<std::size_t>(n);
  p.seed = sampling_seed;
  PointCloud c = preprocess(io::read_point_cloud(path), p);
  return torch::from_blob(c.xyz.data(), {1, n, 3}, torch::kFloat).clone();
}

// MACs of a shared MLP applied at `positions` positions.
double mlp_macs(int in, const std::vector<int>& widths, double positions) {
  double m = 0;
  for (int w : widths) {
    m += static_cast<double>(in) * w * positions;
    in = w;
  }
  return m;
}

// The 1x1 convolutions dominate the arithmetic (docs/design/model.md "Performance"); kNN, softmax and Kabsch are small
// beside them.
double network_macs(const HDMNetOptions& o) {
  double pyramid = 0;
  int in = 0;
  for (const auto& L : o.layers) {
    const double pos = static_cast<double>(L.num_keypoints) * L.k;
    const int C = L.feature_dim();
    pyramid += 2 * mlp_macs(in + 4, L.grouping_mlp, pos);  // detector + descriptor grouping
    pyramid += mlp_macs(3 * C, L.descriptor_mlp, pos);     // descriptor MLP
    pyramid += mlp_macs(C, {C, C, 1}, L.num_keypoints);    // sigma head
    in = C;
  }
  const int C3 = o.layers[2].descriptor_dim(), W = o.coarse_width;
  const double n3 = o.layers[2].num_keypoints;
  double matching = mlp_macs(12 + 2 * C3 + 1, {W, W, W}, n3 * o.coarse_k1);
  matching += mlp_macs(12 + 2 * C3 + 3, {W, W, W}, n3 * o.coarse_k2) + mlp_macs(W, {W, W, 1}, n3);
  for (int l = 0; l < 2; ++l) {
    const int C = o.layers[static_cast<std::size_t>(l)].descriptor_dim();
    const double n = o.layers[static_cast<std::size_t>(l)].num_keypoints;
    matching += mlp_macs(2 * C + 12, {2 * C, 2 * C, 2 * C}, n * o.fine_k) + mlp_macs(2 * C, {2 * C, 2 * C, 1}, n);
    matching += mlp_macs(1, {o.mask_hidden, 2 * C}, n);
  }
  return 2 * pyramid + matching;  // two clouds through the pyramid
}

}  // namespace

static void BM_FPS_16384_to_1024(benchmark::State& state) {
  const auto xyz = cloud_tensor(kScan, 1);
  for (auto _ : state) benchmark::DoNotOptimize(ops::farthest_point_sample(xyz, 1024));
}
BENCHMARK(BM_FPS_16384_to_1024)->Unit(benchmark::kMillisecond);

static void BM_WFPS_1024_to_512(benchmark::State& state) {
  const auto xyz = cloud_tensor(kScan, 1).slice(1, 0, 1024).contiguous();
  const auto sigma = torch::rand({1, 1024});
  for (auto _ : state) benchmark::DoNotOptimize(ops::weighted_farthest_point_sample(xyz, sigma, 512));
}
BENCHMARK(BM_WFPS_1024_to_512)->Unit(benchmark::kMillisecond);

static void BM_KnnKdTree_1024x64_in_16384(benchmark::State& state) {
  const auto xyz = cloud_tensor(kScan, 1);
  const auto q = xyz.slice(1, 0, 1024).contiguous();
  for (auto _ : state) benchmark::DoNotOptimize(ops::knn_kdtree(q, xyz, 64));
}
BENCHMARK(BM_KnnKdTree_1024x64_in_16384)->Unit(benchmark::kMillisecond);

static void BM_KnnBruteForce_1024x64_in_16384(benchmark::State& state) {
  const auto xyz = cloud_tensor(kScan, 1);
  const auto q = xyz.slice(1, 0, 1024).contiguous();
  for (auto _ : state) benchmark::DoNotOptimize(ops::knn_brute_force(q, xyz, 64));
}
BENCHMARK(BM_KnnBruteForce_1024x64_in_16384)->Unit(benchmark::kMillisecond);

static void BM_KnnDescriptor_256x8_in_512_d256(benchmark::State& state) {
  const auto q = torch::rand({1, 256, 256}), r = torch::rand({1, 512, 256});
  for (auto _ : state) benchmark::DoNotOptimize(ops::knn_brute_force(q, r, 8));
}
BENCHMARK(BM_KnnDescriptor_256x8_in_512_d256)->Unit(benchmark::kMicrosecond);

static void BM_WeightedKabsch_1024(benchmark::State& state) {
  const auto x = torch::randn({1, 1024, 3}), y = torch::randn({1, 1024, 3}), w = torch::rand({1, 1024});
  for (auto _ : state) benchmark::DoNotOptimize(ops::weighted_kabsch(x, y, w));
}
BENCHMARK(BM_WeightedKabsch_1024)->Unit(benchmark::kMicrosecond);

static void BM_FeaturePyramid_Paper_TwoClouds(benchmark::State& state) {
  torch::manual_seed(0);
  HDMNet net(HDMNetOptions::paper());
  net->eval();
  const auto both = torch::cat({cloud_tensor(kScan, 1), cloud_tensor(kScan2, 2)}, 0);
  torch::InferenceMode guard;
  for (auto _ : state) benchmark::DoNotOptimize(net->pyramid()->forward(both));
}
BENCHMARK(BM_FeaturePyramid_Paper_TwoClouds)->Unit(benchmark::kMillisecond)->MinTime(3.0);

static void BM_HDMNetForward_Paper(benchmark::State& state) {
  torch::manual_seed(0);
  const auto options = HDMNetOptions::paper();
  HDMNet net(options);
  net->eval();
  const auto src = cloud_tensor(kScan, 1), tgt = cloud_tensor(kScan2, 2);
  torch::InferenceMode guard;
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(src, tgt));
  const double flops = 2 * network_macs(options);
  state.counters["GFLOP"] = flops / 1e9;
  state.counters["GFLOP/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_HDMNetForward_Paper)->Unit(benchmark::kMillisecond)->MinTime(5.0);

// The shipped model (models/hdmnet_kitti.pt: its own widths and sampling) on the real pair, with the time of each part
// (counters, ms per forward): where the network's share of `hdmnet register` goes.
static void BM_HDMNetForward_Shipped(benchmark::State& state) {
  const std::string path = std::string(HDMNET_BENCH_SOURCE_DIR) + "/models/hdmnet_kitti.pt";
  if (!std::filesystem::exists(path)) {
    state.SkipWithError("models/hdmnet_kitti.pt absent");
    return;
  }
  HDMNet net = load_checkpoint(path, torch::kCPU);
  net->eval();
  const int64_t n = net->options().num_points;
  const auto src = cloud_tensor(kScan, 1, n, 1), tgt = cloud_tensor(kScan2, 2, n, 2);
  torch::InferenceMode guard;
  std::map<std::string, double> part_s;
  auto last = hdmnet::SteadyClock::now();
  const auto finished = [&](const char* part) {
    part_s[part] += hdmnet::seconds_since(last);
    last = hdmnet::SteadyClock::now();
  };
  for (auto _ : state) {
    last = hdmnet::SteadyClock::now();
    benchmark::DoNotOptimize(net->forward(src, tgt, finished));
  }
  for (const auto& [part, s] : part_s) state.counters[part + "_ms"] = 1e3 * s / static_cast<double>(state.iterations());
  // HDMNET_BENCH_TRACE=FILE: LibTorch's op-level profile of 3 more forwards (chrome://tracing JSON).
  if (const char* trace = std::getenv("HDMNET_BENCH_TRACE")) {
    torch::autograd::profiler::RecordProfile record(trace);
    for (int i = 0; i < 3; ++i) benchmark::DoNotOptimize(net->forward(src, tgt));
  }
}
BENCHMARK(BM_HDMNetForward_Shipped)->Unit(benchmark::kMillisecond)->MinTime(5.0);

// End to end as the paper times it: read two scans + voxelise + sample + network.
static void BM_EndToEnd_Paper(benchmark::State& state) {
  if (!std::filesystem::exists(kScan)) {
    state.SkipWithError("../shared absent: no real scans");
    return;
  }
  torch::manual_seed(0);
  HDMNet net(HDMNetOptions::paper());
  net->eval();
  for (auto _ : state) {
    geometry::PreprocessOptions p;
    PointCloud s = preprocess(io::read_point_cloud(kScan), p);
    p.seed = 1;
    PointCloud t = preprocess(io::read_point_cloud(kScan2), p);
    torch::InferenceMode guard;
    const auto S = torch::from_blob(s.xyz.data(), {1, 16384, 3}, torch::kFloat);
    const auto T = torch::from_blob(t.xyz.data(), {1, 16384, 3}, torch::kFloat);
    benchmark::DoNotOptimize(net->forward(S, T));
  }
}
BENCHMARK(BM_EndToEnd_Paper)->Unit(benchmark::kMillisecond)->MinTime(5.0);

int main(int argc, char** argv) {
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const char* env = std::getenv("HDMNET_THREADS");
  const int threads = env ? std::atoi(env) : static_cast<int>(std::thread::hardware_concurrency());
  torch::set_num_threads(threads);
  benchmark::AddCustomContext("torch_threads", std::to_string(threads));
  benchmark::AddCustomContext("paper_preset_GFLOP", std::to_string(2 * network_macs(HDMNetOptions::paper()) / 1e9));
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
