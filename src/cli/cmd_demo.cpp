// hdmnet demo: what the project can do so far, on a real KITTI pair when ../shared is present, else on a small
// synthetic scene. It never needs a dataset and never fails for want of one.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/io.h"
#include "hdmnet/core/kabsch.h"
#include "hdmnet/core/kitti.h"
#include "hdmnet/core/knn.h"
#include "hdmnet/core/metrics.h"
#include "hdmnet/core/preprocess.h"
#include "hdmnet/core/random.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

namespace {

// A road with two facades and some poles: enough structure to exercise the pipeline without any data.
PointCloud synthetic_scene(uint64_t seed) {
  Rng rng(seed);
  PointCloud c;
  for (int i = 0; i < 60000; ++i) c.xyz.emplace_back(rng.uniform(-40, 40), rng.uniform(-8, 8), -1.73f);
  for (int i = 0; i < 30000; ++i) {
    const float side = i % 2 ? 8.f : -8.f;
    c.xyz.emplace_back(rng.uniform(-40, 40), side, rng.uniform(-1.73, 8));
  }
  for (int i = 0; i < 6000; ++i) {
    const double a = rng.uniform(0, 2 * M_PI);
    const float x = static_cast<float>(-35 + 10 * (i % 8));
    c.xyz.emplace_back(x + 0.15 * std::cos(a), 6.0 + 0.15 * std::sin(a), rng.uniform(-1.73, 4));
  }
  for (auto& p : c.xyz) p += Eigen::Vector3f(rng.normal(), rng.normal(), rng.normal()) * 0.02f;
  return c;
}

}  // namespace

Command add_demo_command(CLI::App& app) {
  auto seed = std::make_shared<uint64_t>(7);
  CLI::App* sub = app.add_subcommand("demo", "Show the pipeline on a real KITTI pair (if ../shared exists) or a "
                                             "synthetic scene");
  sub->add_option("--seed", *seed, "Seed for sampling and the synthetic scene")->capture_default_str();

  return {sub, [seed] {
            PointCloud source, target;
            Transform T_gt = Transform::Identity();
            std::string what;
            const std::string shared = find_shared_dir();
            if (!shared.empty()) {
              const fs::path root = fs::path(shared) / "data" / "kitti00";
              const auto pairs = read_pair_list((root / "pairs_refined" / "00.txt").string());
              const PairEntry& p = pairs.back();
              const fs::path velo = root / "sequences" / "00" / "velodyne";
              source = read_point_cloud((velo / (p.source + ".bin")).string());
              target = read_point_cloud((velo / (p.target + ".bin")).string());
              T_gt = p.T_target_source;
              what = "real KITTI 00 pair " + p.source + " -> " + p.target + " (" + root.string() + ")";
            } else {
              target = synthetic_scene(*seed);
              T_gt.linear() = rotation_from_ypr(0.2, 0.01, -0.01);
              T_gt.translation() = Eigen::Vector3d(3.0, 0.4, 0.05);
              source = transformed(target, T_gt.inverse());
              what = "synthetic street scene (no ../shared found)";
            }
            std::printf("hdmnet demo: %s\n", what.c_str());
            std::printf("  source %zu points, target %zu points\n", source.size(), target.size());

            const double t0 = now_s();
            PreprocessOptions po;
            po.seed = *seed;
            const PointCloud src = preprocess(source, po);
            po.seed = *seed + 1;
            const PointCloud tgt = preprocess(target, po);
            const double t1 = now_s();
            std::printf("  voxelised at %.1f m and sampled to %zu points each in %.1f ms\n", po.voxel_size_m,
                        src.size(), (t1 - t0) * 1e3);

            // Ground-truth nearest-neighbour residual: how well the two scans overlap under T_gt.
            const KdTree tree(tgt.xyz);
            const PointCloud src_in_tgt = transformed(src, T_gt);
            std::vector<Eigen::Vector3d> xs, ys;
            double sum = 0;
            std::size_t close = 0;
            for (std::size_t i = 0; i < src_in_tgt.size(); ++i) {
              const auto [j, d2] = tree.nearest(src_in_tgt.xyz[i]);
              sum += std::sqrt(d2);
              if (d2 < 0.25f * 0.25f) {  // mutual-overlap correspondences for the Kabsch check
                xs.push_back(src.xyz[i].cast<double>());
                ys.push_back(tgt.xyz[j].cast<double>());
                ++close;
              }
            }
            const double t2 = now_s();
            std::printf("  under the ground truth: mean nearest-neighbour distance %.3f m, %zu of %zu points within "
                        "0.25 m (k-d tree, %.1f ms)\n",
                        sum / static_cast<double>(src.size()), close, src.size(), (t2 - t1) * 1e3);

            const PairError identity = evaluate_pair(Transform::Identity(), T_gt);
            std::printf("  identity as an estimate: RTE %.3f m, RRE %.3f deg, %s\n", identity.rte_m,
                        identity.rre_deg, identity.success ? "success" : "failure");
            const KabschResult k = kabsch(xs, ys);
            const PairError fit = evaluate_pair(k.T_target_source, T_gt);
            std::printf("  Kabsch on ground-truth nearest-neighbour pairs: RTE %.3f m, RRE %.3f deg (%s)\n", fit.rte_m,
                        fit.rre_deg, k.valid ? "valid" : k.reason.c_str());
            std::printf("  registration methods (ICP, FGR, RANSAC, HDMNet) are not built yet.\n");
            return 0;
          }};
}

}  // namespace hdmnet::cli
