#include "hdmnet/viz/registration_figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "hdmnet/core/error.h"

namespace hdmnet::viz {

TopBottom top_bottom_by_confidence(const std::vector<KeypointMatch>& matches, std::size_t k) {
  std::vector<std::size_t> order(matches.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Stable sort by descending confidence: ties keep the lower index first; NaN confidences count as the lowest.
  auto conf = [&](std::size_t i) {
    const double c = matches[i].confidence;
    return std::isnan(c) ? -std::numeric_limits<double>::infinity() : c;
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return conf(a) > conf(b); });
  TopBottom out;
  const std::size_t n_top = std::min(k, order.size());
  out.top.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n_top));
  const std::size_t n_bottom = std::min(k, order.size() - n_top);
  // The least confident, least first; among equal confidences the lower index first, as in the top list.
  std::vector<std::size_t> rest(order.begin() + static_cast<std::ptrdiff_t>(n_top), order.end());
  std::stable_sort(rest.begin(), rest.end(), [&](std::size_t a, std::size_t b) { return conf(a) < conf(b); });
  out.bottom.assign(rest.begin(), rest.begin() + static_cast<std::ptrdiff_t>(n_bottom));
  return out;
}

std::vector<bool> classify_inliers(const std::vector<KeypointMatch>& matches, const Transform& T, double threshold_m) {
  std::vector<bool> out(matches.size());
  for (std::size_t i = 0; i < matches.size(); ++i)
    out[i] = (T * matches[i].source - matches[i].target).norm() < threshold_m;
  return out;
}

namespace {

constexpr Color kTargetColor{0.12, 0.47, 0.71, 0.55};
constexpr Color kSourceColor{0.93, 0.66, 0.05, 0.55};
constexpr Color kCloudGrey{0.72, 0.72, 0.72, 1.0};
constexpr Color kLayerColors[3] = {{0.12, 0.47, 0.71, 1.0}, {0.85, 0.37, 0.01, 1.0}, {0.58, 0.0, 0.70, 1.0}};

Series points_series(const std::string& label, const std::vector<Eigen::Vector3f>& points, Color color,
                     double radius_px) {
  Series s;
  s.label = label;
  s.style = SeriesStyle::kPoints;
  s.color = color;
  s.point_radius_px = radius_px;
  s.x.reserve(points.size());
  s.y.reserve(points.size());
  for (const auto& p : points) {
    s.x.push_back(p.x());
    s.y.push_back(p.y());
  }
  return s;
}

// A cloud moved by T (the registered source; the identity for the target), seen from above.
Series cloud_series(const std::string& label, const PointCloud& cloud, const Transform& T, Color color,
                    double radius_px) {
  std::vector<Eigen::Vector3f> moved;
  moved.reserve(cloud.size());
  for (const auto& p : cloud.xyz) moved.push_back((T * p.cast<double>()).cast<float>());
  return points_series(label, moved, color, radius_px);
}

void set_square_view(Plot& plot, double half_extent_m) {
  if (half_extent_m <= 0) return;
  plot.x.min = plot.y.min = -half_extent_m;
  plot.x.max = plot.y.max = half_extent_m;
}

std::string fmt(const char* format, double a, double b = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

}  // namespace

Plot registration_plot(const RegistrationFigure& f) {
  if (!f.source || !f.target) throw Error("registration figure: the source and target clouds must be given");
  Plot plot;
  plot.equal_aspect = true;
  plot.legend = LegendPosition::kTopRight;
  plot.x.label = "x (m, target frame)";
  plot.y.label = "y (m)";
  plot.title = f.title;
  const bool has_gt = f.T_ground_truth.has_value();
  if (!f.matches.empty() && !has_gt) plot.title += " (no ground truth: inliers judged against the estimate)";

  plot.series.push_back(cloud_series("target", *f.target, Transform::Identity(), kTargetColor, 0.9));
  plot.series.push_back(cloud_series("source, registered", *f.source, f.T_estimate, kSourceColor, 0.9));

  double extent = f.half_extent_m;
  if (!f.matches.empty()) {
    const TopBottom tb = top_bottom_by_confidence(f.matches, f.k);
    const std::vector<bool> inlier =
        classify_inliers(f.matches, has_gt ? *f.T_ground_truth : f.T_estimate, f.inlier_threshold_m);
    // [class][group]: class 0 inliers (green), 1 outliers (red); group 0 the most confident (solid), 1 the least
    // (dashed).
    Series lines[2][2], ends[2];
    std::size_t count[2] = {0, 0};
    const std::vector<std::size_t>* groups[2] = {&tb.top, &tb.bottom};
    for (int g = 0; g < 2; ++g)
      for (std::size_t i : *groups[g]) {
        const int c = inlier[i] ? 0 : 1;
        ++count[c];
        // From where the estimate puts the source keypoint to where the network says it belongs.
        const Eigen::Vector3d a = f.T_estimate * f.matches[i].source, b = f.matches[i].target;
        for (const Eigen::Vector3d& p : {a, b}) {
          lines[c][g].x.push_back(p.x());
          lines[c][g].y.push_back(p.y());
          ends[c].x.push_back(p.x());
          ends[c].y.push_back(p.y());
          if (extent > 0) extent = std::max({extent, std::abs(p.x()) + 3.0, std::abs(p.y()) + 3.0});
        }
        lines[c][g].x.push_back(std::nan(""));
        lines[c][g].y.push_back(std::nan(""));
      }
    const std::size_t drawn = tb.top.size() + tb.bottom.size();
    const std::string against = has_gt ? "ground truth" : "estimate";
    const char* what[2] = {"inlier", "outlier"};
    const char* cmp[2] = {" < ", " >= "};
    for (int c = 0; c < 2; ++c) {
      for (int g = 0; g < 2; ++g) {
        lines[c][g].style = SeriesStyle::kLine;
        lines[c][g].color = c == 0 ? kInlierColor : kOutlierColor;
        lines[c][g].line_width_px = 2.5;
        lines[c][g].dashed = g == 1;
      }
      lines[c][0].label = std::string(what[c]) + ": " + std::to_string(count[c]) + " of " + std::to_string(drawn) +
                          " (error" + cmp[c] + fmt("%.3g", f.inlier_threshold_m) + " m vs " + against + ")";
      ends[c].style = SeriesStyle::kPoints;
      ends[c].color = lines[c][0].color;
      ends[c].point_radius_px = 3.5;
      plot.series.push_back(lines[c][0]);
      plot.series.push_back(lines[c][1]);
      plot.series.push_back(ends[c]);
    }
    // Legend-only entries (no data) for the two line styles.
    Series solid, dashed;
    solid.label = "solid: the " + std::to_string(tb.top.size()) + " most confident coarse matches";
    dashed.label = "dashed: the " + std::to_string(tb.bottom.size()) + " least confident";
    solid.color = dashed.color = Color{0.2, 0.2, 0.2, 1};
    solid.line_width_px = dashed.line_width_px = 2.5;
    dashed.dashed = true;
    plot.series.push_back(solid);
    plot.series.push_back(dashed);
  }
  set_square_view(plot, extent);
  return plot;
}

ImageOptions registration_image_options() {
  ImageOptions o;
  o.width_px = 1000;
  o.height_px = 1000;
  return o;
}

void write_registration_png(const std::string& path, const RegistrationFigure& figure) {
  write_png(path, registration_plot(figure), registration_image_options());
}

std::vector<Plot> keypoint_plots(const RegistrationDetails& d, double half_extent_m, const std::string& caption) {
  std::vector<Plot> plots;
  for (int side = 0; side < 2; ++side) {
    const PointCloud& cloud = side == 0 ? d.source : d.target;
    const auto& keypoints = side == 0 ? d.source_keypoints : d.target_keypoints;
    for (int l = 0; l < 3; ++l) {
      Plot p;
      p.equal_aspect = true;
      p.legend = LegendPosition::kTopRight;
      p.title = std::string(side == 0 ? "Source" : "Target") + ", layer " + std::to_string(l + 1) + ": " +
                std::to_string(keypoints[l].size()) + " keypoints";
      if (!caption.empty()) p.title += " (" + caption + ")";
      p.x.label = "x (m)";
      p.y.label = "y (m)";
      p.series.push_back(cloud_series("input (" + std::to_string(cloud.size()) + " points)", cloud,
                                      Transform::Identity(), kCloudGrey, 0.9));
      p.series.push_back(points_series("keypoints", keypoints[l], kLayerColors[l], 2.6));
      set_square_view(p, half_extent_m);
      plots.push_back(std::move(p));
    }
  }
  return plots;
}

ImageOptions keypoint_image_options() {
  ImageOptions o;
  o.width_px = 600;
  o.height_px = 600;
  o.font_size_px = 13;
  return o;
}

void write_keypoints_png(const std::string& path, const RegistrationDetails& details, double half_extent_m,
                         const std::string& caption) {
  write_png_grid(path, keypoint_plots(details, half_extent_m, caption), 3, keypoint_image_options());
}

}  // namespace hdmnet::viz
