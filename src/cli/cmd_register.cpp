// hdmnet register SRC TGT: T_target_source of two scans with HDMNet (or HDMNet refined by ICP), its confidence and
// timings. The method comes from the same registry as `hdmnet eval`'s (hdmnet, hdmnet_icp), on the same input.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/io/io.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"
#include "hdmnet/registration/registration.h"

namespace hdmnet::cli {

namespace {
// The verification's measurements and whether it passed; null when none ran.
nlohmann::json verification_json(const Verification& v) {
  if (!v.measured) return nullptr;
  nlohmann::json j;
  for (const auto& [k, value] : verification_values(v)) j[k] = value;
  j["weakest_direction"] = {v.weakest_direction.x(), v.weakest_direction.y(), v.weakest_direction.z()};
  j["passed"] = v.reason.empty();
  return j;
}

// What `register` reports, as JSON or as text.
struct Report {
  std::string source, target, method, refine, model_text, model_id, out;
  bool robust = false, trained = false;
  RegistrationResult r;
  double read_ms = 0, load_ms = 0;
};

void print_json(const Report& p) {
  const RegistrationResult& r = p.r;
  const Eigen::Matrix4d M = r.T_target_source.matrix();
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({M(i, 0), M(i, 1), M(i, 2), M(i, 3)});
  nlohmann::json j = {
      {"source", p.source},      {"target", p.target},         {"method", p.method},
      {"T_target_source", rows}, {"confidence", r.confidence}, {"refine", p.refine},
      {"robust", p.robust},      {"valid", r.valid},           {"reason", r.reason()},
      {"note", r.note()},        {"warning", r.warning},       {"model", p.model_text},
      {"model_id", p.model_id},  {"trained", p.trained},       {"verification", verification_json(r.verification)}};
  nlohmann::json& times = j["timings_ms"];
  times["read"] = p.read_ms;
  for (const auto& [k, ms] : timing_values(r.timings)) times[k] = ms;
  times["end_to_end"] = p.read_ms + r.timings.end_to_end_ms;  // from reading the files
  times["model_load"] = p.load_ms;
  std::cout << j.dump(2) << "\n";
}

void print_text(const Report& p) {
  const RegistrationResult& r = p.r;
  const Timings& tm = r.timings;
  const Verification& v = r.verification;
  const bool refined = p.refine != "none";
  const Eigen::Matrix4d M = r.T_target_source.matrix();
  std::printf("T_target_source =\n");
  for (int i = 0; i < 4; ++i) std::printf("  % .9f % .9f % .9f % .9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
  std::printf("confidence: %.4f (%s)\n", r.confidence,
              refined              ? "ICP's fitness"
              : tm.fallback_ms > 0 ? "RANSAC's inlier ratio"
                                   : "the network's");
  if (refined)
    std::printf("refined:    by point-to-plane ICP%s in %.1f ms\n", p.refine == "icp_fast" ? " (fast preset)" : "",
                tm.refinement_ms);
  std::printf("valid:      %s\n", r.valid ? "yes" : ("NO: " + r.reason()).c_str());
  if (v.measured)
    std::printf(
        "verified:   overlap %.2f, weakest constraint %.3f, best shift %+.1f m at ratio %.2f, best "
        "turn %+.0f deg at ratio %.2f\n",
        v.overlap, v.constraint, v.slip_m, v.slip_ratio, v.turn_deg, v.turn_ratio);
  if (!r.note().empty()) std::printf("note:       %s\n", r.note().c_str());
  if (!r.warning.empty()) std::printf("warning:    %s\n", r.warning.c_str());
  std::printf("model:      %s (%s)\n", p.model_text.c_str(), p.model_id.c_str());
  char icp_text[32] = "";
  if (refined) std::snprintf(icp_text, sizeof icp_text, ", ICP %.1f", tm.refinement_ms);
  if (tm.fallback_ms > 0) std::snprintf(icp_text, sizeof icp_text, ", fallback %.1f", tm.fallback_ms);
  std::printf(
      "time:       %.1f ms end to end (read %.1f, preprocess %.1f, network %.1f%s, verification "
      "%.1f); model load %.1f ms\n",
      p.read_ms + tm.end_to_end_ms, p.read_ms, tm.preprocess_ms, tm.network_ms, icp_text, tm.verification_ms,
      p.load_ms);
  if (!p.out.empty()) std::printf("wrote %s\n", p.out.c_str());
}
}  // namespace

Command add_register_command(CLI::App& app) {
  struct Args {
    std::string source, target, model, sensor, out, device = "cpu", refine = "none", mounting;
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
  CLI::Option* model_option =
      sub->add_option("--model", a->model, "Checkpoint (default: the shipped model, models/hdmnet_kitti.pt)");
  sub->add_option("--sensor", a->sensor,
                  "The shipped model for this sensor, and its scans' mounting: kitti (HDL-64E) or nuscenes (HDL-32E, "
                  "LIDAR_TOP axes), or a sensor profile's name (hdl64e, hdl32e, ...)")
      ->excludes(model_option);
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
                  "The scans' axes: kitti (x forward, y left) or nuscenes (LIDAR_TOP: x right, y forward); default: "
                  "those of the model's sensor (kitti for the shipped model). The result is in the scans' own")
      ->check(CLI::IsMember({"kitti", "nuscenes"}));
  sub->add_flag("--robust", a->robust,
                "Robust mode (the hdmnet_robust method of hdmnet eval): the most confident of 3 samplings; when all "
                "are declined, yaw hypotheses every 30 deg; when the one kept is declined or fails the verification, "
                "RANSAC, and the output says so")
      ->excludes(sub->get_option("--refine"));

  return {
      sub, [a] {
        configure_libraries(a->threads);
        const std::string method_name = hdmnet_method_name(a->refine, a->robust);
        const MethodRegistry registry = default_method_registry();
        if (!registry.has(method_name))
          throw Error("--refine " + a->refine + " needs Open3D, which this training-only build of hdmnet leaves out");
        const std::string model_path = a->sensor.empty() ? resolve_model(a->model) : resolve_sensor_model(a->sensor);
        std::map<std::string, std::string> settings = {{"model", model_path}, {"device", a->device}};
        if (!a->mounting.empty()) settings["sensor_mounting"] = a->mounting;  // else the model's (registration_options)
        MethodConfig config = front_end_config(a->seed, model::runtime_threads(), settings);
        const auto t0 = SteadyClock::now();
        const std::unique_ptr<RegistrationMethod> method = registry.create(method_name, config);
        const double load_ms = ms_since(t0);
        const auto t1 = SteadyClock::now();
        const PointCloud source = io::read_point_cloud(a->source);
        const PointCloud target = io::read_point_cloud(a->target);
        const double read_ms = ms_since(t1);
        RegistrationResult r;
        try {
          r = register_scans(*method, source, target);
        } catch (const Error& e) {  // a degenerate cloud: name its file
          const std::string what = e.what();
          if (what.rfind("target", 0) == 0) throw FileError(a->target, what);
          if (what.rfind("source", 0) == 0) throw FileError(a->source, what);
          throw Error(a->source + ", " + a->target + ": " + what);  // a pair-wide problem (the voxel grid's range)
        }
        if (!r.valid && !r.declined) throw Error("register: " + method_name + " failed: " + r.message);
        Report report{a->source, a->target, method_name, a->refine, {},      {},
                      a->out,    a->robust, false,       r,         read_ms, load_ms};
        report.trained = model::checkpoint_is_trained(model_path);
        report.model_text = model::describe_model(model_path, report.trained);
        report.model_id = model::model_id(model_path);
        if (!a->out.empty()) io::write_point_cloud(a->out, transformed(source, r.T_target_source));
        if (a->json)
          print_json(report);
        else
          print_text(report);
        return 0;
      }};
}

}  // namespace hdmnet::cli
