// What `hdmnet demo` and `hdmnet visualize` share: the output folder, clouds thinned for drawing, the HDMNet
// pictures (the paper's Fig. 5a and 5b) and the way estimates are printed. No LibTorch, no Open3D.
#pragma once

#include <optional>
#include <string>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/registration/registration_details.h"

namespace hdmnet::cli {

/// Creates `dir` with its parents; FileError naming it when that fails or when it exists as a file.
void make_output_dir(const std::string& dir);

/// A scan thinned for a bird's-eye picture (0.25 m voxels): 120k raw points blur into a blot.
PointCloud display_cloud(const PointCloud& scan);

struct HDMNetFigures {
  std::string registration;  ///< DIR/registration.png (Fig. 5a)
  std::string keypoints;     ///< DIR/keypoints.png (Fig. 5b)
};
/// Writes both pictures into `dir` (atomically). `title` heads Fig. 5a, e.g. "HDMNet on a simulated pair";
/// `model` (the model's id, model::model_id) is named in both pictures' titles, so a picture always says which
/// weights drew it; `half_extent_m`: the view is [-h, h] m around the target's sensor in x and y.
HDMNetFigures write_hdmnet_figures(const std::string& dir, const PointCloud& source_display,
                                   const PointCloud& target_display, const RegistrationDetails& details,
                                   const std::optional<Transform>& T_gt, const std::string& title,
                                   const std::string& model, double half_extent_m = 50.0);

/// Writes a bird's-eye view of one method's alignment (no correspondences) to `path`.
void write_alignment_figure(const std::string& path, const PointCloud& source_display, const PointCloud& target_display,
                            const Transform& T_estimate, const std::string& title, double half_extent_m = 50.0);

/// "RTE 0.123 m, RRE 0.456 deg" against the ground truth.
std::string error_text(const Transform& T_estimate, const Transform& T_gt);
/// The 4x4 matrix, one indented row per line.
std::string matrix_text(const Transform& T);

}  // namespace hdmnet::cli
