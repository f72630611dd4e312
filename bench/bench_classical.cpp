// Google Benchmark of the classical baselines' stages on the real KITTI pair 10 -> 0 (7.5 m apart), prepared as the
// evaluation prepares it (0.3 m voxels, 16384 points): FPFH, mutual matching, and each method end to end.
// Skips when ../shared is absent. Threads: BENCH_THREADS env (default 1).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "hdmnet/classical/features.h"
#include "hdmnet/classical/icp.h"
#include "hdmnet/classical/methods.h"
#include "hdmnet/classical/registry.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"

using namespace hdmnet;

namespace {
int threads() {
  const char* t = std::getenv("BENCH_THREADS");
  return t ? std::max(1, std::atoi(t)) : 1;
}
struct Pair {
  bool ok = false;
  PointCloud source, target;
};
const Pair& pair() {
  static const Pair p = [] {
    Pair out;
    const std::string velo = std::string(HDMNET_BENCH_SHARED_DIR) + "/data/kitti00/sequences/00/velodyne/";
    if (!std::filesystem::exists(velo + "000010.bin")) return out;
    geometry::PreprocessOptions po;
    po.seed = 1;
    out.source = preprocess(io::read_point_cloud(velo + "000010.bin"), po);
    po.seed = 2;
    out.target = preprocess(io::read_point_cloud(velo + "000000.bin"), po);
    out.ok = true;
    return out;
  }();
  return p;
}
#define REQUIRE_PAIR(state)                  \
  if (!pair().ok) {                          \
    state.SkipWithError("../shared absent"); \
    return;                                  \
  }
}  // namespace

static void BM_Fpfh(benchmark::State& state) {
  REQUIRE_PAIR(state);
  FpfhOptions o;
  o.num_threads = threads();
  for (auto _ : state) benchmark::DoNotOptimize(compute_fpfh(pair().source, o));
}
BENCHMARK(BM_Fpfh)->Unit(benchmark::kMillisecond);

static void BM_MutualMatching(benchmark::State& state) {
  REQUIRE_PAIR(state);
  FpfhOptions o;
  o.num_threads = threads();
  const Eigen::MatrixXd fs = compute_fpfh(pair().source, o), ft = compute_fpfh(pair().target, o);
  FeatureMatchOptions m;
  m.num_threads = threads();
  for (auto _ : state) benchmark::DoNotOptimize(match_features(fs, ft, m));
}
BENCHMARK(BM_MutualMatching)->Unit(benchmark::kMillisecond);

static void BM_Method(benchmark::State& state, const char* name) {
  REQUIRE_PAIR(state);
  ClassicalCommonOptions c;
  c.num_threads = threads();
  const std::string n = name;
  std::unique_ptr<RegistrationMethod> m = n == "icp_p2p"    ? make_icp_p2p_method(c)
                                          : n == "icp_p2pl" ? make_icp_p2pl_method(c)
                                          : n == "fgr"      ? make_fgr_method(c)
                                                            : make_ransac_method(c);
  for (auto _ : state) benchmark::DoNotOptimize(m->register_pair(pair().source, pair().target));
}
BENCHMARK_CAPTURE(BM_Method, icp_p2p, "icp_p2p")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Method, icp_p2pl, "icp_p2pl")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Method, fgr, "fgr")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Method, ransac, "ransac")->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  hdmnet::quiet_open3d_logging();  // Open3D's process-wide log level, once, as the hdmnet tool's main sets it
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
