// hdmnet visualize SRC TGT --out DIR: register a pair with HDMNet and draw it (the paper's Fig. 5a and 5b).
#include <cstdio>
#include <optional>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "figures.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/transform_io.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"

namespace hdmnet::cli {
namespace {

// layers.txt: each layer's cumulative estimate T_target_source, one line per layer (1, 2, 3), 12 numbers row-major
// [R | t] (the KITTI pair-list layout).
void write_layers_txt(const std::string& path, const RegistrationDetails& d) {
  std::ostringstream out;
  out.precision(12);
  for (const Transform& T : d.layer_T_target_source) {
    const Eigen::Matrix4d M = T.matrix();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) out << M(i, j) << (i == 2 && j == 3 ? '\n' : ' ');
  }
  io::write_file_atomically(path, out.str());
}

// matches.csv: every layer's correspondences (source keypoint in the source frame, virtual correspondence in the
// target frame, confidence), for analyses the pictures do not make.
void write_matches_csv(const std::string& path, const RegistrationDetails& d) {
  std::ostringstream out;
  out.precision(9);
  out << "layer,source_x,source_y,source_z,target_x,target_y,target_z,confidence\n";
  auto rows = [&](int layer, const std::vector<KeypointMatch>& matches) {
    for (const KeypointMatch& m : matches)
      out << layer << ',' << m.source.x() << ',' << m.source.y() << ',' << m.source.z() << ',' << m.target.x() << ','
          << m.target.y() << ',' << m.target.z() << ',' << m.confidence << '\n';
  };
  rows(1, d.fine_matches[0]);
  rows(2, d.fine_matches[1]);
  rows(3, d.coarse_matches);
  io::write_file_atomically(path, out.str());
}

}  // namespace

Command add_visualize_command(CLI::App& app) {
  struct Args {
    std::string source, target, model, gt, out;
    int threads = 0;
    uint64_t seed = 0;
    double extent_m = 50;
    bool fine_from_gt = false;
    int fine_passes = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "visualize",
      "Register SRC onto TGT with HDMNet and write registration.png (bird's-eye view with the most and "
      "least confident correspondences), keypoints.png (keypoints of layers 1-3), matches.csv (every layer's "
      "correspondences) and layers.txt (every layer's estimate) into DIR");
  sub->add_option("SRC", a->source, "Source scan (.bin, .pcd.bin, .pcd, .ply)")->required();
  sub->add_option("TGT", a->target, "Target scan")->required();
  sub->add_option("--out", a->out, "Output folder (created)")->required();
  sub->add_option("--model", a->model, "Checkpoint (default: the shipped model, models/hdmnet_kitti.pt)");
  sub->add_option("--gt", a->gt,
                  "Ground truth T_target_source: a text file with a 4x4 matrix (16 numbers) or a 3x4 "
                  "row-major [R | t] (12 numbers, the KITTI pair-list layout); inliers are judged "
                  "against it");
  sub->add_flag("--fine-from-gt", a->fine_from_gt,
                "A diagnostic: the fine layers (2 and 1) start at --gt instead of at the coarse estimate, to show the "
                "error they make by themselves")
      ->needs("--gt");
  sub->add_option("--fine-passes", a->fine_passes, "Passes of the fine layers (0: the model's own)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--threads", a->threads, "LibTorch threads (0 = all cores)")->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed of the random sampling")->capture_default_str();
  sub->add_option("--extent", a->extent_m,
                  "Half-width of the bird's-eye views in metres, around the target's "
                  "sensor (widened to show every drawn correspondence)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);

  return {sub, [a] {
            // Every input is checked before the (slower) network runs.
            std::optional<Transform> T_gt;
            if (!a->gt.empty()) T_gt = io::read_transform_file(a->gt);
            const PointCloud source = io::read_point_cloud(a->source);
            const PointCloud target = io::read_point_cloud(a->target);
            make_output_dir(a->out);
            configure_libraries(a->threads);
            const std::string model_path = resolve_model(a->model);
            model::HDMNetRegistrationOptions net_options;
            net_options.model_path = model_path;
            net_options.seed = a->seed;
            net_options.fine_passes = a->fine_passes;
            model::HDMNetRegistration net(net_options);
            if (!net.trained()) std::fprintf(stderr, "hdmnet: warning: %s\n", net.describe().c_str());
            if (a->fine_from_gt) std::printf("the fine layers start at --gt (--fine-from-gt)\n");
            const RegistrationDetails d =
                net.register_scans_detailed(source, target, a->fine_from_gt ? T_gt : std::nullopt);
            const std::string variant = net.variant();  // an ablation's or HRegNet mode's pictures say so
            const std::string label = !net.trained()    ? "HDMNet (RANDOM WEIGHTS)"
                                      : variant.empty() ? "HDMNet"
                                                        : "HDMNet (" + variant + ")";
            const HDMNetFigures figs = write_hdmnet_figures(a->out, display_cloud(source), display_cloud(target), d,
                                                            T_gt, label, model::model_id(model_path), a->extent_m);
            std::printf("T_target_source =\n%s", matrix_text(d.result.T_target_source).c_str());
            std::printf("confidence: %.4f\n", d.result.confidence);
            if (T_gt) {
              std::printf("against --gt: %s\n", error_text(d.result.T_target_source, *T_gt).c_str());
              // Where the error comes from: each layer's estimate, keypoint repeatability, the coarse matches.
              const LayerDiagnostics g = diagnose_layers(d, *T_gt);
              for (int l = 2; l >= 0; --l)
                std::printf("  layer %d: %s, keypoint repeatability (1 m) %.1f%%\n", l + 1,
                            error_text(d.layer_T_target_source[static_cast<std::size_t>(l)], *T_gt).c_str(),
                            100 * g.repeatability[static_cast<std::size_t>(l)]);
              std::printf("  coarse: %d of the %d most confident correspondences within 1 m of the truth\n",
                          g.coarse_top_inliers, g.coarse_top);
            }
            std::printf("model:      %s\n", net.describe().c_str());
            const std::string matches_csv = a->out + "/matches.csv";
            write_matches_csv(matches_csv, d);
            const std::string layers_txt = a->out + "/layers.txt";
            write_layers_txt(layers_txt, d);
            std::printf("wrote %s\nwrote %s\nwrote %s\nwrote %s\n", figs.registration.c_str(), figs.keypoints.c_str(),
                        matches_csv.c_str(), layers_txt.c_str());
            return 0;
          }};
}

}  // namespace hdmnet::cli
