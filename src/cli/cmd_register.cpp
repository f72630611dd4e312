// hdmnet register SRC TGT: T_target_source of two scans with HDMNet (or HDMNet refined by ICP), its confidence and
// timings. The method comes from the same registry as `hdmnet eval`'s (hdmnet, hdmnet_icp), on the same input.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/io.h"
#include "hdmnet/core/preprocess.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"

namespace hdmnet::cli {

Command add_register_command(CLI::App& app) {
  struct Args {
    std::string source, target, model, out, device = "cpu", refine = "none", mounting = "kitti";
    bool json = false, robust = false;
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
                  "the scans voxelised at 0.3 m and sampled to 16384 points, as the hdmnet_icp method of hdmnet eval; "
                  "icp_fast: the same on 2048 / 8192 of those points, stopping earlier (hdmnet_icp_fast: ~5x faster, "
                  "converges less often from a poor start)")
      ->check(CLI::IsMember({"none", "icp", "icp_fast"}))
      ->capture_default_str();
  sub->add_option("--sensor-mounting", a->mounting,
                  "The scans' axes: kitti (x forward, y left) or nuscenes (LIDAR_TOP: x right, y forward); the network "
                  "was trained in KITTI's, the result is in the scans' own")
      ->check(CLI::IsMember({"kitti", "nuscenes"}))
      ->capture_default_str();
  sub->add_flag("--robust", a->robust,
                "Robust mode (the hdmnet_robust method of hdmnet eval): the most confident of 3 samplings; when all "
                "are declined, yaw hypotheses every 30 deg; when the one kept is declined or fails the verification, "
                "RANSAC, and the output says so")
      ->excludes(sub->get_option("--refine"));

  return {
      sub, [a] {
        model::configure_runtime(a->threads);
        const bool refined = a->refine != "none";
        const std::string method_name = a->robust ? "hdmnet_robust" : refined ? "hdmnet_" + a->refine : "hdmnet";
        const MethodRegistry registry = default_method_registry();
        if (!registry.has(method_name))
          throw Error("--refine " + a->refine + " needs Open3D, which this training-only build of hdmnet leaves out");
        const std::string model_path = resolve_model(a->model);
        MethodConfig config;  // the dataset's input (voxel 0.3 m, 16384 points), as hdmnet eval prepares it
        config.preprocess.seed = a->seed;
        config.seed = a->seed;
        config.num_threads = model::runtime_threads();
        config.settings = {{"model", model_path}, {"device", a->device}, {"sensor_mounting", a->mounting}};
        const auto t0 = SteadyClock::now();
        const std::unique_ptr<RegistrationMethod> method = registry.create(method_name, config);
        const double load_ms = ms_since(t0);
        const auto t1 = SteadyClock::now();
        const PointCloud source = read_point_cloud(a->source);
        const PointCloud target = read_point_cloud(a->target);
        const double read_ms = ms_since(t1);
        const auto t2 = SteadyClock::now();
        PreparedPair in;
        try {
          in = prepare_pair(source, target, method->preprocessing());
        } catch (const Error& e) {  // a degenerate cloud: name its file
          const std::string what = e.what();
          throw FileError(what.rfind("target", 0) == 0 ? a->target : a->source, what);
        }
        const double prep_ms = ms_since(t2);
        const RegistrationResult r = method->register_pair(in.source, in.target);
        if (!r.valid && !r.declined) throw Error("register: " + method_name + " failed: " + r.message);
        const std::string reason = r.valid ? "" : r.message;  // declined: why the estimate is not trusted
        const std::string note = r.valid ? r.message : "";
        const auto stage = [&r](const char* name) {
          const auto it = r.stage_times_ms.find(name);
          return it == r.stage_times_ms.end() ? 0.0 : it->second;
        };
        const double verify_ms = stage("verification");
        const double network_ms = method_name == "hdmnet" ? r.method_time_ms - verify_ms
                                  : a->robust             ? stage("samplings") + stage("yaw_hypotheses")
                                                          : stage("hdmnet");
        const double fallback_ms = stage("fallback");
        const double refine_ms = stage("icp");
        const double total_ms = read_ms + prep_ms + r.method_time_ms;
        const bool trained = model::checkpoint_is_trained(model_path);
        const std::string model_text = model::describe_model(model_path, trained);
        const std::string model_id = model::model_id(model_path);
        if (!a->out.empty()) write_point_cloud(a->out, transformed(source, r.T_target_source));
        const Eigen::Matrix4d M = r.T_target_source.matrix();
        const Verification& v = r.verification;
        if (a->json) {
          nlohmann::json rows = nlohmann::json::array();
          for (int i = 0; i < 4; ++i) rows.push_back({M(i, 0), M(i, 1), M(i, 2), M(i, 3)});
          nlohmann::json j = {
              {"source", a->source},
              {"target", a->target},
              {"method", method_name},
              {"T_target_source", rows},
              {"confidence", r.confidence},
              {"refine", a->refine},
              {"robust", a->robust},
              {"valid", r.valid},
              {"reason", reason},
              {"note", note},
              {"model", model_text},
              {"model_id", model_id},
              {"trained", trained},
              {"verification", v.measured ? nlohmann::json{{"overlap", v.overlap},
                                                           {"constraint", v.constraint},
                                                           {"weakest_direction",
                                                            {v.weakest_direction.x(), v.weakest_direction.y(),
                                                             v.weakest_direction.z()}},
                                                           {"slip_ratio", v.slip_ratio},
                                                           {"slip_m", v.slip_m},
                                                           {"turn_ratio", v.turn_ratio},
                                                           {"turn_deg", v.turn_deg},
                                                           {"passed", v.reason.empty()}}
                                          : nlohmann::json()},
              {"timings_ms",
               {{"read", read_ms},
                {"preprocess", prep_ms},
                {"network", network_ms},
                {"refine", refine_ms},
                {"fallback", fallback_ms},
                {"verification", verify_ms},
                {"end_to_end", total_ms},
                {"model_load", load_ms}}}};
          std::cout << j.dump(2) << "\n";
        } else {
          std::printf("T_target_source =\n");
          for (int i = 0; i < 4; ++i) std::printf("  % .9f % .9f % .9f % .9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
          std::printf("confidence: %.4f (%s)\n", r.confidence,
                      refined           ? "ICP's fitness"
                      : fallback_ms > 0 ? "RANSAC's inlier ratio"
                                        : "the network's");
          if (refined)
            std::printf("refined:    by point-to-plane ICP%s in %.1f ms\n",
                        a->refine == "icp_fast" ? " (fast preset)" : "", refine_ms);
          std::printf("valid:      %s\n", r.valid ? "yes" : ("NO: " + reason).c_str());
          if (v.measured)
            std::printf(
                "verified:   overlap %.2f, weakest constraint %.3f, best shift %+.1f m at ratio %.2f, best "
                "turn %+.0f deg at ratio %.2f\n",
                v.overlap, v.constraint, v.slip_m, v.slip_ratio, v.turn_deg, v.turn_ratio);
          if (!note.empty()) std::printf("note:       %s\n", note.c_str());
          std::printf("model:      %s (%s)\n", model_text.c_str(), model_id.c_str());
          char icp_text[32] = "";
          if (refined) std::snprintf(icp_text, sizeof icp_text, ", ICP %.1f", refine_ms);
          if (fallback_ms > 0) std::snprintf(icp_text, sizeof icp_text, ", fallback %.1f", fallback_ms);
          std::printf(
              "time:       %.1f ms end to end (read %.1f, preprocess %.1f, network %.1f%s, verification "
              "%.1f); model load %.1f ms\n",
              total_ms, read_ms, prep_ms, network_ms, icp_text, verify_ms, load_ms);
          if (!a->out.empty()) std::printf("wrote %s\n", a->out.c_str());
        }
        return 0;
      }};
}

}  // namespace hdmnet::cli
