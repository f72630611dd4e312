// hdmnet register SRC TGT: T_target_source of two scans with HDMNet, its confidence and timings.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/io.h"
#include "hdmnet/core/preprocess.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"
#if !HDMNET_TRAIN_ONLY
#include "hdmnet/classical/icp.h"
#endif

namespace hdmnet::cli {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Command add_register_command(CLI::App& app) {
  struct Args {
    std::string source, target, model, out, device = "cpu", refine = "none";
    bool json = false;
    int threads = 0;
    uint64_t seed = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("register",
                                     "Register SRC onto TGT with HDMNet: prints T_target_source (4x4), "
                                     "the confidence and timings");
  sub->add_option("SRC", a->source, "Source scan (.bin, .pcd.bin, .pcd, .ply)")->required();
  sub->add_option("TGT", a->target, "Target scan")->required();
  sub->add_option("--model", a->model, "Checkpoint (default: the shipped model, models/hdmnet_kitti.pt)");
  sub->add_flag("--json", a->json, "Print one JSON object: T_target_source, confidence, timings in ms");
  sub->add_option("--out", a->out, "Write the source transformed into the target frame (any supported format)");
  sub->add_option("--threads", a->threads, "LibTorch threads (0 = all cores)")->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed of the random sampling")->capture_default_str();
  sub->add_option("--device", a->device, "cpu, or cuda when built against a CUDA LibTorch")->capture_default_str();
  sub->add_option("--refine", a->refine,
                  "icp: refine the network's estimate by coarse-to-fine point-to-plane ICP (1.0 -> 0.5 -> 0.3 m) on "
                  "the scans voxelised at 0.3 m and sampled to 16384 points, as the hdmnet_icp method of hdmnet eval")
      ->check(CLI::IsMember({"none", "icp"}))
      ->capture_default_str();

  return {sub, [a] {
            model::configure_runtime(a->threads);
            const auto t0 = std::chrono::steady_clock::now();
            model::HDMNetRegistration net({a->model, a->device, a->seed});
            const double load_ms = ms_since(t0);
            const auto t1 = std::chrono::steady_clock::now();
            const PointCloud source = read_point_cloud(a->source);
            const PointCloud target = read_point_cloud(a->target);
            const double read_ms = ms_since(t1);
            RegistrationResult r = net.register_scans(source, target);
            double refine_ms = 0;
            if (a->refine == "icp") {
#if HDMNET_TRAIN_ONLY
              throw Error("--refine icp needs Open3D, which this training-only build of hdmnet leaves out");
#else
              const auto t2 = std::chrono::steady_clock::now();
              PreprocessOptions p;  // the dataset's input, as hdmnet_icp gets it in hdmnet eval
              p.seed = a->seed;
              const PointCloud s = preprocess(source, p);
              p.seed += 1;
              const PointCloud t = preprocess(target, p);
              IcpOptions icp;
              icp.num_threads = a->threads;
              const RegistrationResult refined =
                  icp_point_to_plane_multiscale(s, t, r.T_target_source, {1.0, 0.5, 0.3}, icp);
              if (!refined.valid) throw Error("--refine icp: ICP found no correspondences near the network's estimate");
              r.T_target_source = refined.T_target_source;
              refine_ms = ms_since(t2);
#endif
            }
            const double total_ms = read_ms + r.stage_times_ms.at("preprocess") + r.method_time_ms + refine_ms;
            if (!a->out.empty()) write_point_cloud(a->out, transformed(source, r.T_target_source));
            const Eigen::Matrix4d M = r.T_target_source.matrix();
            if (a->json) {
              nlohmann::json rows = nlohmann::json::array();
              for (int i = 0; i < 4; ++i) rows.push_back({M(i, 0), M(i, 1), M(i, 2), M(i, 3)});
              nlohmann::json j = {{"source", a->source},
                                  {"target", a->target},
                                  {"T_target_source", rows},
                                  {"confidence", r.confidence},
                                  {"refine", a->refine},
                                  {"valid", r.valid},
                                  {"model", net.describe()},
                                  {"trained", net.trained()},
                                  {"timings_ms",
                                   {{"read", read_ms},
                                    {"preprocess", r.stage_times_ms.at("preprocess")},
                                    {"network", r.method_time_ms},
                                    {"refine", refine_ms},
                                    {"end_to_end", total_ms},
                                    {"model_load", load_ms}}}};
              std::cout << j.dump(2) << "\n";
            } else {
              if (!net.trained()) std::fprintf(stderr, "hdmnet: warning: %s\n", net.describe().c_str());
              std::printf("T_target_source =\n");
              for (int i = 0; i < 4; ++i)
                std::printf("  % .9f % .9f % .9f % .9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
              std::printf("confidence: %.4f (the network's)\n", r.confidence);
              if (a->refine == "icp") std::printf("refined:    by point-to-plane ICP in %.1f ms\n", refine_ms);
              std::printf("model:      %s\n", net.describe().c_str());
              std::printf(
                  "time:       %.1f ms end to end (read %.1f, preprocess %.1f, network %.1f); model load "
                  "%.1f ms\n",
                  total_ms, read_ms, r.stage_times_ms.at("preprocess"), r.method_time_ms, load_ms);
              if (!a->out.empty()) std::printf("wrote %s\n", a->out.c_str());
            }
            return 0;
          }};
}

}  // namespace hdmnet::cli
