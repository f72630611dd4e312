#include "figures.h"

#include <cstdio>
#include <filesystem>

#include "hdmnet/core/error.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/viz/registration_figures.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

void make_output_dir(const std::string& dir) {
  if (dir.empty()) throw Error("no output folder given (--out DIR)");
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw FileError(dir, "exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw FileError(dir, "cannot create the folder: " + ec.message());
}

PointCloud display_cloud(const PointCloud& scan) { return voxel_downsample(remove_non_finite(scan), 0.25); }

HDMNetFigures write_hdmnet_figures(const std::string& dir, const PointCloud& source_display,
                                   const PointCloud& target_display, const RegistrationDetails& d,
                                   const std::optional<Transform>& T_gt, const std::string& title,
                                   const std::string& model, double half_extent_m) {
  viz::RegistrationFigure f;
  f.title = title + " (model " + model + ")";
  if (T_gt) f.title += ": " + error_text(d.result.T_target_source, *T_gt);
  f.source = &source_display;
  f.target = &target_display;
  f.T_estimate = d.result.T_target_source;
  f.T_ground_truth = T_gt;
  f.matches = d.coarse_matches;
  f.half_extent_m = half_extent_m;
  HDMNetFigures out;
  out.registration = (fs::path(dir) / "registration.png").string();
  out.keypoints = (fs::path(dir) / "keypoints.png").string();
  viz::write_registration_png(out.registration, f);
  viz::write_keypoints_png(out.keypoints, d, half_extent_m, model);
  return out;
}

void write_alignment_figure(const std::string& path, const PointCloud& source_display, const PointCloud& target_display,
                            const Transform& T_estimate, const std::string& title, double half_extent_m) {
  viz::RegistrationFigure f;
  f.title = title;
  f.source = &source_display;
  f.target = &target_display;
  f.T_estimate = T_estimate;
  f.half_extent_m = half_extent_m;
  viz::write_registration_png(path, f);
}

std::string error_text(const Transform& T_estimate, const Transform& T_gt) {
  const geometry::PairError e = geometry::evaluate_pair(T_estimate, T_gt);
  char buf[96];
  std::snprintf(buf, sizeof buf, "RTE %.3f m, RRE %.3f deg", e.rte_m, e.rre_deg);
  return buf;
}

std::string matrix_text(const Transform& T) {
  const Eigen::Matrix4d M = T.matrix();
  std::string out;
  char buf[128];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(buf, sizeof buf, "  % .9f % .9f % .9f % .9f\n", M(i, 0), M(i, 1), M(i, 2), M(i, 3));
    out += buf;
  }
  return out;
}

}  // namespace hdmnet::cli
