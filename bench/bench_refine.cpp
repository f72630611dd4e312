// Refinement variants measured side by side (the goal: a refinement of at most 40 ms at RTE <= 0.04 m): on every
// real KITTI pair of ../shared/data (kitti00 pairs_refined and kitti00_50), each pair prepared as the evaluation
// prepares it (0.3 m voxels, 16384 points, the pair's own seeds), the shipped network's estimate refined by Open3D's
// point-to-plane ICP and GICP at several sizes, scales and stopping rules, all in one run so that the times compare.
// Prints a markdown table: time per refinement (conversion and normals included, as the refined method pays them)
// and the errors against the ground truth.
//   bench_refine [--sim ROOT SEQUENCES N] [--model M] [--threads T]
// --sim: the first N pairs (i, i + 10) of a simulated KITTI-layout dataset instead (the validation sequences of the
// training data, to choose a refinement without looking at the real pairs). Defaults: the real pairs, the shipped
// model of the source tree, 2 threads.
#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "hdmnet/classical/registry.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"

using namespace hdmnet;

namespace {

struct Variant {
  Variant(std::string n, RefinementOptions r) : name(std::move(n)), refinement(std::move(r)) {}
  std::string name;
  RefinementOptions refinement;
  std::vector<double> ms, rte, rre;
  int failures = 0;
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const std::string shared = HDMNET_BENCH_SHARED_DIR;
  std::string model = std::string(HDMNET_BENCH_SOURCE_DIR) + "/models/hdmnet_kitti.pt", sim_root, sim_sequences;
  std::size_t sim_pairs = 0;
  int threads = 2;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sim" && i + 3 < argc) {
      sim_root = argv[++i];
      sim_sequences = argv[++i];
      sim_pairs = static_cast<std::size_t>(std::atol(argv[++i]));
    } else if (a == "--model" && i + 1 < argc) {
      model = argv[++i];
    } else if (a == "--threads" && i + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: bench_refine [--sim ROOT SEQUENCES N] [--model M] [--threads T]\n");
      return 2;
    }
  }
  model::configure_runtime(threads);
  quiet_open3d_logging();
  // Allocations kept for reuse, as `hdmnet` keeps them (fresh memory is slow to touch here: docs/design/model.md).
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  std::vector<ScanPair> pairs;
  if (!sim_root.empty()) {
    DatasetOptions d;
    d.root = sim_root;
    d.sequences = sim_sequences;
    pairs = load_eval_pairs(d);
    // Every k-th pair, so that the N spread over the sequences.
    std::vector<ScanPair> spread;
    const std::size_t step = std::max<std::size_t>(1, pairs.size() / std::max<std::size_t>(1, sim_pairs));
    for (std::size_t i = 0; i < pairs.size() && spread.size() < sim_pairs; i += step) spread.push_back(pairs[i]);
    pairs = spread;
  } else {
    if (!std::filesystem::exists(shared + "/data/kitti00_50")) {
      std::fprintf(stderr, "bench_refine: %s/data/kitti00 and kitti00_50 are needed\n", shared.c_str());
      return 77;
    }
    for (const auto& [dir, lists] :
         {std::pair<std::string, std::string>{"kitti00", "pairs_refined"}, {"kitti00_50", "pairs"}}) {
      DatasetOptions d;
      d.root = shared + "/data/" + dir;
      d.pairs_dir = d.root + "/" + lists;
      d.sequences = "00";
      for (ScanPair p : load_eval_pairs(d)) {
        p.id = dir + ":" + p.id;
        pairs.push_back(p);
      }
    }
  }
  model::HDMNetRegistrationOptions mo;
  mo.model_path = model;
  model::HDMNetRegistration net(mo);

  // Each variant is a RefinementOptions, run by refine_registration: the code hdmnet_icp runs.
  auto variant = [threads](RefinementOptions::Kind kind, std::vector<double> distances, std::size_t ns, std::size_t nt,
                           double relative) {
    RefinementOptions r;
    r.kind = kind;
    r.distances_m = std::move(distances);
    r.source_points = ns;
    r.target_points = nt;
    r.icp.num_threads = threads;
    if (relative > 0) r.icp.relative_fitness = r.icp.relative_rmse = relative;  // stop early (default 1e-6)
    return r;
  };
  const auto p2pl = RefinementOptions::Kind::kPointToPlane, gicp = RefinementOptions::Kind::kGeneralized;
  std::vector<Variant> variants = {
      {"p2pl 1.0/0.5/0.3 m, 16384 / 16384 (hdmnet_icp's default)", variant(p2pl, {1.0, 0.5, 0.3}, 0, 0, 0)},
      {"p2pl 1.0/0.5/0.3 m, 4096 / 16384", variant(p2pl, {1.0, 0.5, 0.3}, 4096, 16384, 0)},
      {"p2pl 1.0/0.5/0.3 m, 4096 / 8192", variant(p2pl, {1.0, 0.5, 0.3}, 4096, 8192, 0)},
      {"p2pl 0.5/0.3 m, 4096 / 16384, stop at 1e-4", variant(p2pl, {0.5, 0.3}, 4096, 16384, 1e-4)},
      {"p2pl 1.0/0.5/0.3 m, 2048 / 8192", variant(p2pl, {1.0, 0.5, 0.3}, 2048, 8192, 0)},
      {"p2pl 1.0/0.5/0.3 m, 2048 / 8192, stop at 1e-4", variant(p2pl, {1.0, 0.5, 0.3}, 2048, 8192, 1e-4)},
      {"GICP 1.0 m, 16384 / 16384", variant(gicp, {1.0}, 0, 0, 0)},
      {"GICP 1.0 m, 4096 / 16384", variant(gicp, {1.0}, 4096, 16384, 0)},
      {"GICP 1.0 m, 4096 / 8192, stop at 1e-4", variant(gicp, {1.0}, 4096, 8192, 1e-4)},
      {"GICP 1.0 m, 2048 / 8192, stop at 1e-4", variant(gicp, {1.0}, 2048, 8192, 1e-4)},
      {"GICP 0.5 m, 2048 / 8192, stop at 1e-4", variant(gicp, {0.5}, 2048, 8192, 1e-4)},
      {"GICP 1.0 m, 2048 / 4096, stop at 1e-4", variant(gicp, {1.0}, 2048, 4096, 1e-4)},
      {"GICP 1.0 m, 1024 / 4096, stop at 1e-4", variant(gicp, {1.0}, 1024, 4096, 1e-4)},
  };
  std::vector<double> net_ms, net_rte;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const ScanPair& p = pairs[i];
    geometry::PreprocessOptions po = net.preprocessing();
    po.seed = eval_pair_seed(p.id, 0);
    const geometry::PreparedPair in =
        prepare_pair(io::read_point_cloud(p.source_path), io::read_point_cloud(p.target_path), po);
    const RegistrationResult r0 = net.register_pair(in.source, in.target);
    net_ms.push_back(r0.timings.method_ms);
    net_rte.push_back(geometry::evaluate_pair(r0.T_target_source, p.T_target_source).rte_m);
    for (Variant& v : variants) {
      const auto t0 = SteadyClock::now();
      const RegistrationResult r = refine_registration(in.source, in.target, r0.T_target_source, v.refinement, po.seed);
      v.ms.push_back(ms_since(t0));
      const geometry::PairError e = geometry::evaluate_pair(r.T_target_source, p.T_target_source);
      if (!r.valid || !e.success) {
        ++v.failures;
        continue;
      }
      v.rte.push_back(e.rte_m);
      v.rre.push_back(e.rre_deg);
    }
    std::fprintf(stderr, "\rbench_refine: %zu/%zu pairs", i + 1, pairs.size());
  }
  std::fprintf(stderr, "\n");
  std::printf("%zu %s pairs; from HDMNet's estimate (network %.0f ms mean, RTE %.3f m mean); %d threads\n\n",
              pairs.size(),
              sim_root.empty() ? "real KITTI" : ("simulated (" + sim_root + " " + sim_sequences + ")").c_str(),
              mean(net_ms), mean(net_rte), threads);
  std::printf(
      "| refinement (source / target points) | mean ms | median ms | RTE (m) | median RTE (m) | RTE > 0.1 m | max RTE "
      "(m) "
      "| RRE (deg) | failed |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Variant& v : variants) {
    const auto rough = std::count_if(v.rte.begin(), v.rte.end(), [](double e) { return e > 0.1; });
    std::printf("| %s | %.1f | %.1f | %.3f | %.3f | %ld | %.3f | %.3f | %d |\n", v.name.c_str(), mean(v.ms),
                median(v.ms), mean(v.rte), median(v.rte), static_cast<long>(rough),
                v.rte.empty() ? 0.0 : *std::max_element(v.rte.begin(), v.rte.end()), mean(v.rre), v.failures);
  }
  return 0;
}
