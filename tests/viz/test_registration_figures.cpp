// The Fig. 5 pictures: the selection and inlier logic against hand computations, and the PNGs decoded by Cairo
// (size, and the colour drawn where a known correspondence or keypoint lies).
#include <gtest/gtest.h>

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "hdmnet/viz/registration_figures.h"
#include "test_util.h"

namespace hdmnet::viz {
namespace {

KeypointMatch match(Eigen::Vector3d s, Eigen::Vector3d t, double c) { return {s, t, c}; }

std::vector<KeypointMatch> with_confidences(const std::vector<double>& c) {
  std::vector<KeypointMatch> m;
  for (double v : c) m.push_back(match({0, 0, 0}, {0, 0, 0}, v));
  return m;
}

// A PNG file decoded by Cairo: size and 8-bit RGB at a pixel.
struct Decoded {
  int w = 0, h = 0;
  std::vector<std::array<int, 3>> rgb;
  std::array<int, 3> at(double x, double y) const {  // the pixel that contains the point (x, y)
    return rgb[static_cast<std::size_t>(std::floor(y)) * w + static_cast<std::size_t>(std::floor(x))];
  }
};
Decoded decode_png_file(const std::string& path) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  Decoded d;
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << path;
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) return d;
  d.w = cairo_image_surface_get_width(s);
  d.h = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  for (int y = 0; y < d.h; ++y)
    for (int x = 0; x < d.w; ++x) {
      uint32_t v;  // premultiplied ARGB, native endian; the pictures are opaque
      std::memcpy(&v, data + y * stride + 4 * x, 4);
      d.rgb.push_back({static_cast<int>((v >> 16) & 255), static_cast<int>((v >> 8) & 255), static_cast<int>(v & 255)});
    }
  cairo_surface_destroy(s);
  return d;
}

bool has_label(const Plot& plot, const std::string& label) {
  for (const auto& s : plot.series)
    if (s.label == label) return true;
  return false;
}

bool greenish(const std::array<int, 3>& c) { return c[1] > 140 && c[0] < 90 && c[2] < 90; }
bool reddish(const std::array<int, 3>& c) { return c[0] > 170 && c[1] < 90 && c[2] < 90; }

}  // namespace

TEST(RegistrationFigures, TopAndBottomByConfidence) {
  // Sorted by hand: 0.9 (1), 0.9 (3), 0.7 (5), 0.5 (0), 0.3 (4), 0.1 (2).
  const auto m = with_confidences({0.5, 0.9, 0.1, 0.9, 0.3, 0.7});
  TopBottom tb = top_bottom_by_confidence(m, 2);
  EXPECT_EQ(tb.top, (std::vector<std::size_t>{1, 3}));  // the tie keeps the lower index first
  EXPECT_EQ(tb.bottom, (std::vector<std::size_t>{2, 4}));
  tb = top_bottom_by_confidence(m, 4);  // fewer than 2k: the bottom list gets what is left, never a repeat
  EXPECT_EQ(tb.top, (std::vector<std::size_t>{1, 3, 5, 0}));
  EXPECT_EQ(tb.bottom, (std::vector<std::size_t>{2, 4}));
  tb = top_bottom_by_confidence(m, 0);
  EXPECT_TRUE(tb.top.empty() && tb.bottom.empty());
  tb = top_bottom_by_confidence({}, 5);
  EXPECT_TRUE(tb.top.empty() && tb.bottom.empty());
  // NaN counts as the lowest confidence.
  tb = top_bottom_by_confidence(with_confidences({0.2, std::nan(""), 0.8}), 1);
  EXPECT_EQ(tb.top, (std::vector<std::size_t>{2}));
  EXPECT_EQ(tb.bottom, (std::vector<std::size_t>{1}));
}

TEST(RegistrationFigures, InliersUnderOneMetreAgainstTheGivenTransform) {
  Transform T = Transform::Identity();
  T.linear() = geometry::rotation_from_ypr(M_PI / 2, 0, 0);  // (x, y) -> (-y, x)
  T.translation() = Eigen::Vector3d(1, 0, 0);
  // T * (1, 0, 0) = (1, 1, 0) by hand.
  const std::vector<KeypointMatch> m = {
      match({1, 0, 0}, {1, 1, 0}, 0.5),      // error 0
      match({1, 0, 0}, {1.6, 1.8, 0}, 0.5),  // error sqrt(0.36 + 0.64) = 1.0: not under 1 m
      match({1, 0, 0}, {1, 1, 0.99}, 0.5),   // error 0.99
      match({0, 2, 0}, {-1, 0, 0}, 0.5),     // T * (0, 2, 0) = (-1, 0, 0): error 0
      match({0, 2, 0}, {1, 0, 0}, 0.5),      // error 2
  };
  EXPECT_EQ(classify_inliers(m, T), (std::vector<bool>{true, false, true, true, false}));
  EXPECT_EQ(classify_inliers(m, T, 2.5), (std::vector<bool>{true, true, true, true, true}));
}

TEST(RegistrationFigures, RegistrationPngShowsInliersGreenAndOutliersRed) {
  hdmnet::test::TempDir dir;
  PointCloud target, source;
  for (int i = 0; i < 200; ++i) {
    target.xyz.emplace_back(-40.f + 0.4f * i, 35.f, 0.f);
    source.xyz.emplace_back(-40.f + 0.4f * i, 38.f, 0.f);
  }
  RegistrationFigure f;
  f.title = "test";
  f.source = &source;
  f.target = &target;
  f.T_estimate.translation() = Eigen::Vector3d(-5, 0, 0);  // the estimate is 5 m off; the ground truth is identity
  f.T_ground_truth = Transform::Identity();
  f.k = 1;
  f.matches = {
      match({10, -10, 0}, {10.5, -10, 0}, 0.9),  // 0.5 m vs the ground truth: inlier; drawn (-> 5, -10) to (10.5, -10)
      match({-10, -30, 0}, {-14, -30, 0}, 0.1),  // 4 m: outlier; drawn from (-15, -30) to (-14, -30)
      match({20, 20, 0}, {20, 28, 0}, 0.5),      // neither top-1 nor bottom-1: not drawn
  };
  const std::string path = dir.file("registration.png");
  write_registration_png(path, f);
  const Decoded img = decode_png_file(path);
  const ImageOptions o = registration_image_options();
  ASSERT_EQ(img.w, o.width_px);
  ASSERT_EQ(img.h, o.height_px);

  const Plot plot = registration_plot(f);
  const auto [gx, gy] = data_to_pixel(plot, o, 7.75, -10);  // the middle of the inlier's line
  EXPECT_TRUE(greenish(img.at(gx, gy))) << img.at(gx, gy)[0] << " " << img.at(gx, gy)[1] << " " << img.at(gx, gy)[2];
  const auto [rx, ry] = data_to_pixel(plot, o, -14.5, -30);
  EXPECT_TRUE(reddish(img.at(rx, ry))) << img.at(rx, ry)[0] << " " << img.at(rx, ry)[1] << " " << img.at(rx, ry)[2];
  const auto [nx, ny] = data_to_pixel(plot, o, 17.5, 24);  // the middle of the undrawn match's line
  EXPECT_FALSE(greenish(img.at(nx, ny)) || reddish(img.at(nx, ny)));
  // The clouds (a point each, off the grid lines): the target at y = 35 in blue, the source moved 5 m left at
  // y = 38 in yellow.
  const auto [tx, ty] = data_to_pixel(plot, o, -19.6, 35);
  EXPECT_GT(img.at(tx, ty)[2], img.at(tx, ty)[0]) << "target blue";
  const auto [sx, sy] = data_to_pixel(plot, o, -20.2, 38);
  EXPECT_GT(img.at(sx, sy)[0], img.at(sx, sy)[2]) << "source yellow";

  // The legend counts what was drawn; the ground truth decided.
  EXPECT_TRUE(has_label(plot, "inlier: 1 of 2 (error < 1 m vs ground truth)"));
  EXPECT_TRUE(has_label(plot, "outlier: 1 of 2 (error >= 1 m vs ground truth)"));
  EXPECT_TRUE(has_label(plot, "solid: the 1 most confident coarse matches"));
  EXPECT_TRUE(has_label(plot, "dashed: the 1 least confident"));
  EXPECT_EQ(plot.title, "test");

  // Without ground truth the estimate judges (the first match is 5.5 m off under it) and the title says so.
  f.T_ground_truth.reset();
  const Plot no_gt = registration_plot(f);
  EXPECT_NE(no_gt.title.find("no ground truth"), std::string::npos) << no_gt.title;
  EXPECT_TRUE(has_label(no_gt, "inlier: 0 of 2 (error < 1 m vs estimate)"));
  // Without matches: the two clouds only (the baselines' pictures).
  f.matches.clear();
  EXPECT_EQ(registration_plot(f).series.size(), 2u);
  f.source = nullptr;
  EXPECT_THROW(registration_plot(f), Error);
}

TEST(RegistrationFigures, KeypointsPngHasAPanelPerLayerForSourceAndTarget) {
  hdmnet::test::TempDir dir;
  RegistrationDetails d;
  for (int i = 0; i < 500; ++i) {
    d.source.xyz.emplace_back(-30.f + 0.12f * i, 0.f, 0.f);
    d.target.xyz.emplace_back(0.f, -30.f + 0.12f * i, 0.f);
  }
  for (int l = 0; l < 3; ++l) {
    d.source_keypoints[l] = {Eigen::Vector3f(-20.f + 10.f * l, 20.f, 0.f)};
    d.target_keypoints[l] = {Eigen::Vector3f(20.f, -20.f + 10.f * l, 0.f), Eigen::Vector3f(25.f, 25.f, 0.f)};
  }
  const std::string path = dir.file("keypoints.png");
  write_keypoints_png(path, d);
  const Decoded img = decode_png_file(path);
  const ImageOptions o = keypoint_image_options();
  ASSERT_EQ(img.w, 3 * o.width_px);
  ASSERT_EQ(img.h, 2 * o.height_px);
  const std::vector<Plot> plots = keypoint_plots(d);
  ASSERT_EQ(plots.size(), 6u);
  EXPECT_EQ(plots[0].title, "Source, layer 1: 1 keypoints");
  EXPECT_EQ(plots[5].title, "Target, layer 3: 2 keypoints");
  // Each keypoint in its panel is drawn in its layer's (saturated) colour, not the cloud's grey.
  for (int p = 0; p < 6; ++p) {
    const int l = p % 3, row = p / 3;
    const Eigen::Vector3f k = row == 0 ? d.source_keypoints[l][0] : d.target_keypoints[l][0];
    auto [x, y] = data_to_pixel(plots[p], o, k.x(), k.y());
    const auto c = img.at(x + l * o.width_px, y + row * o.height_px);
    const int spread = std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]});
    EXPECT_GT(spread, 100) << "panel " << p << ": " << c[0] << " " << c[1] << " " << c[2];
  }
  // The cloud, light grey, where no keypoint is: the source's line at (10, 0) in panel 0.
  auto [x, y] = data_to_pixel(plots[0], o, 10.02, 0);
  const auto c = img.at(x, y);
  EXPECT_LT(std::max({c[0], c[1], c[2]}) - std::min({c[0], c[1], c[2]}), 20) << c[0] << " " << c[1] << " " << c[2];
  EXPECT_LT(c[0], 230);
}

}  // namespace hdmnet::viz
