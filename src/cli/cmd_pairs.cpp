// hdmnet pairs: HRegNet-format pair lists (one file per sequence) from the poses of a KITTI-layout dataset, with
// the ground truth optionally refined by point-to-plane ICP the way the registration benchmarks build theirs.
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "commands.h"
#include "hdmnet/classical/icp.h"
#include "hdmnet/classical/registry.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

namespace {

// The benchmark's refinement input (../shared/data/kitti00/README.md): ground (z < -1.3 m) and the points
// within 3 m removed, then 0.2 m voxels.
PointCloud refinement_cloud(const std::string& path) {
  const PointCloud raw = io::read_point_cloud(path, {io::CloudFormat::kAuto, io::NonFinitePolicy::kDrop, false});
  PointCloud kept;
  kept.reserve(raw.size(), false, false);
  for (const auto& p : raw.xyz)
    if (p.z() >= -1.3f && p.norm() >= 3.0f) kept.xyz.push_back(p);
  if (kept.empty()) throw FileError(path, "no points left after removing ground and near points");
  return voxel_downsample(kept, 0.2);
}

// How the refinement moved the pose-derived transforms.
struct Refinement {
  std::size_t refined = 0;
  double sum_dt = 0.0, max_dt = 0.0;  ///< translation changes, metres
};

// Each pair's transform refined by multiscale point-to-plane ICP on `threads` threads (the first error stops the
// rest and is rethrown); a pair whose ICP is not valid keeps its pose-derived transform.
Refinement refine_pairs(const std::vector<ScanPair>& pairs, std::vector<io::PairEntry>& entries, int threads,
                        const std::string& label) {
  Refinement out;
  ProgressBar bar(label, pairs.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&] {
    IcpOptions icp;
    icp.num_threads = 1;
    icp.max_iterations = 60;
    for (std::size_t k; (k = next.fetch_add(1)) < pairs.size();) {
      try {
        const PointCloud src = refinement_cloud(pairs[k].source_path);
        const PointCloud dst = refinement_cloud(pairs[k].target_path);
        const RegistrationResult r =
            icp_point_to_plane_multiscale(src, dst, pairs[k].T_target_source, {1.0, 0.5, 0.3}, icp);
        std::lock_guard<std::mutex> lock(mutex);
        if (r.valid) {
          const double dt = (r.T_target_source.translation() - pairs[k].T_target_source.translation()).norm();
          entries[k].T_target_source = r.T_target_source;
          ++out.refined;
          out.sum_dt += dt;
          out.max_dt = std::max(out.max_dt, dt);
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        next = pairs.size();
      }
      bar.update(++done);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  bar.finish();
  if (error) std::rethrow_exception(error);
  return out;
}

}  // namespace

Command add_pairs_command(CLI::App& app) {
  struct Args {
    std::string root, sequences = "08-10", out;
    int gap = 10, threads = 1;
    bool refine = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("pairs",
                                     "Write HRegNet-format pair lists (i, i+gap) with ground truth from the "
                                     "poses of a KITTI-layout dataset");
  sub->add_option("--root", a->root, "Dataset root (sequences/, poses/)")->required();
  sub->add_option("--sequences", a->sequences, "A range 08-10 or a list 08,09,10")->capture_default_str();
  sub->add_option("--gap", a->gap, "Frames between source and target")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--out", a->out, "Folder for the lists PAIRS_DIR/NN.txt")->required();
  sub->add_flag("--refine-icp", a->refine,
                "Refine each pose-derived transform by point-to-plane ICP (ground and near points removed, 0.2 m "
                "voxels, correspondence distances 1.0 -> 0.5 -> 0.3 m)");
  sub->add_option("--threads", a->threads, "Threads for the refinement")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);

  return {sub, [a] {
            quiet_open3d_logging();  // Open3D's warnings would break the progress bar; the results say what failed
            std::error_code ec;
            fs::create_directories(a->out, ec);
            if (ec) throw FileError(a->out, "cannot create folder: " + ec.message());
            for (int seq : io::parse_sequence_list(a->sequences)) {
              const auto pairs = kitti_pairs_from_poses(a->root, {seq}, a->gap);
              std::vector<io::PairEntry> entries(pairs.size());
              for (std::size_t k = 0; k < pairs.size(); ++k)
                entries[k] = {fs::path(pairs[k].source_path).stem().string(),
                              fs::path(pairs[k].target_path).stem().string(), pairs[k].T_target_source};
              Refinement r;
              if (a->refine && !pairs.empty())
                r = refine_pairs(pairs, entries, a->threads, "refine " + io::sequence_name(seq));
              const std::string list = (fs::path(a->out) / (io::sequence_name(seq) + ".txt")).string();
              io::write_pair_list(list, entries);
              std::printf("%s: %zu pairs (gap %d)", list.c_str(), entries.size(), a->gap);
              if (a->refine)
                std::printf(", %zu refined by ICP (translation changed by %.3f m on average, at most %.3f m)",
                            r.refined, r.refined ? r.sum_dt / static_cast<double>(r.refined) : 0.0, r.max_dt);
              std::printf("\n");
            }
            return 0;
          }};
}

}  // namespace hdmnet::cli
