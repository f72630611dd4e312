// Pictures of one registration, after the paper's Fig. 5: (a) a bird's-eye view of the registered source over the
// target with the most and least confident coarse correspondences, green for inliers and red for outliers; (b) the
// keypoints of each pyramid layer over the cloud. Built on plot.h (Cairo stays in the .cpp).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/registration/registration_details.h"
#include "hdmnet/viz/plot.h"

namespace hdmnet::viz {

/// Indices of the k most confident matches (most confident first) and of the k least confident (least first).
/// The two lists never share an index: with fewer than 2k matches the bottom list gets what the top list left.
/// Ties keep the lower index first.
struct TopBottom {
  std::vector<std::size_t> top, bottom;
};
TopBottom top_bottom_by_confidence(const std::vector<KeypointMatch>& matches, std::size_t k);

/// For each match: |T_target_source * source - target| < threshold_m (the paper's inlier test, 1 m).
std::vector<bool> classify_inliers(const std::vector<KeypointMatch>& matches, const Transform& T_target_source,
                                   double threshold_m = 1.0);

inline const Color kInlierColor{0.0, 0.70, 0.0, 1.0};
inline const Color kOutlierColor{0.90, 0.0, 0.0, 1.0};

/// Fig. 5a. `source` is drawn moved by T_estimate over `target`; each selected match is a line from
/// T_estimate * source keypoint to its correspondence, classified against T_ground_truth when there is one,
/// else against T_estimate (and the title says so).
struct RegistrationFigure {
  std::string title;                   ///< e.g. "HDMNet: RTE 0.08 m, RRE 0.21 deg"
  const PointCloud* source = nullptr;  ///< any cloud in the source frame (e.g. the voxelised scan)
  const PointCloud* target = nullptr;
  Transform T_estimate = Transform::Identity();
  std::optional<Transform> T_ground_truth;
  std::vector<KeypointMatch> matches;  ///< the coarse correspondences; empty = the clouds only (baselines)
  std::size_t k = 5;                   ///< top-k and bottom-k by confidence
  double inlier_threshold_m = 1.0;
  /// The view: [-h, h] around the target's origin (the sensor), widened to show every drawn match;
  /// <= 0: from the data.
  double half_extent_m = 50.0;
};
Plot registration_plot(const RegistrationFigure& figure);
/// The image size registration figures are drawn at (one square panel).
ImageOptions registration_image_options();
void write_registration_png(const std::string& path, const RegistrationFigure& figure);

/// Fig. 5b: one panel per layer (1, 2, 3) with the cloud in light grey and that layer's keypoints on top; a row
/// for the source and one for the target. A non-empty `caption` (e.g. the model's id) ends every panel's title.
std::vector<Plot> keypoint_plots(const RegistrationDetails& details, double half_extent_m = 50.0,
                                 const std::string& caption = "");
/// Panel size of the keypoint figure (three columns, two rows).
ImageOptions keypoint_image_options();
void write_keypoints_png(const std::string& path, const RegistrationDetails& details, double half_extent_m = 50.0,
                         const std::string& caption = "");

}  // namespace hdmnet::viz
