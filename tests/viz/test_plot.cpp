// The plotting module: PNG/SVG output of the right size, drawing where the data say, ticks, and bad input.
#include <gtest/gtest.h>

#include <cairo.h>

#include <cmath>
#include <cstring>

#include "hdmnet/core/error.h"
#include "hdmnet/viz/plot.h"
#include "test_util.h"

namespace hdmnet::viz {
namespace {

// Width and height from a PNG's IHDR chunk (bytes 16-23, big-endian), after checking the signature.
std::pair<uint32_t, uint32_t> png_size(const std::string& png) {
  EXPECT_GE(png.size(), 24u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  auto be32 = [&](std::size_t o) {
    return (uint32_t(uint8_t(png[o])) << 24) | (uint32_t(uint8_t(png[o + 1])) << 16) |
           (uint32_t(uint8_t(png[o + 2])) << 8) | uint32_t(uint8_t(png[o + 3]));
  };
  return {be32(16), be32(20)};
}

// Decodes PNG bytes with Cairo (an independent reader of what we wrote).
struct Image {
  int w = 0, h = 0;
  std::vector<uint32_t> argb;
  uint32_t at(int x, int y) const { return argb[static_cast<std::size_t>(y) * w + x]; }
};
Image decode(const std::string& png) {
  struct Reader {
    const std::string* s;
    std::size_t pos = 0;
  } reader{&png};
  cairo_surface_t* surface = cairo_image_surface_create_from_png_stream(
      [](void* closure, unsigned char* data, unsigned int length) {
        auto* r = static_cast<Reader*>(closure);
        if (r->pos + length > r->s->size()) return CAIRO_STATUS_READ_ERROR;
        std::memcpy(data, r->s->data() + r->pos, length);
        r->pos += length;
        return CAIRO_STATUS_SUCCESS;
      },
      &reader);
  Image img;
  EXPECT_EQ(cairo_surface_status(surface), CAIRO_STATUS_SUCCESS);
  img.w = cairo_image_surface_get_width(surface);
  img.h = cairo_image_surface_get_height(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const unsigned char* data = cairo_image_surface_get_data(surface);
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) {
      uint32_t v;
      std::memcpy(&v, data + y * stride + 4 * x, 4);
      img.argb.push_back(v);
    }
  cairo_surface_destroy(surface);
  return img;
}

bool is_pure_red(uint32_t argb) {
  const int r = (argb >> 16) & 255, g = (argb >> 8) & 255, b = argb & 255;
  return r > 200 && g < 40 && b < 40;
}

Plot line_plot() {
  Plot p;
  p.title = "Recall";
  p.x.label = "threshold (m)";
  p.y.label = "recall (%)";
  p.x.min = 0, p.x.max = 10, p.y.min = 0, p.y.max = 10;
  Series s;
  s.label = "flat";
  s.x = {0, 10};
  s.y = {5, 5};
  s.color = {1, 0, 0, 1};
  s.line_width_px = 4;
  p.series.push_back(s);
  return p;
}

TEST(Plot, PngHasTheRequestedSize) {
  ImageOptions o;
  o.width_px = 640;
  o.height_px = 480;
  EXPECT_EQ(png_size(render_png(line_plot(), o)), std::make_pair(640u, 480u));
  EXPECT_EQ(png_size(render_png_grid({line_plot(), line_plot(), line_plot()}, 2, o)), std::make_pair(1280u, 960u));
}

TEST(Plot, DrawsTheLineWhereTheDataSay) {
  ImageOptions o;
  const Image img = decode(render_png(line_plot(), o));
  ASSERT_EQ(img.w, 800);
  // The horizontal red line at y = 5 of [0, 10]: find its row in the image's middle column...
  int red_row = -1, red_top = -1, red_bottom = -1;
  for (int y = 0; y < img.h; ++y)
    if (is_pure_red(img.at(img.w / 2, y))) {
      if (red_top < 0) red_top = y;
      red_bottom = y;
    }
  ASSERT_GE(red_top, 0) << "no red pixel in the middle column";
  red_row = (red_top + red_bottom) / 2;
  EXPECT_LE(red_bottom - red_top, 6) << "a 4 px line";
  // ...which must lie half way between the frame's top and bottom (the frame: the first/last dark rows at x = w/3).
  int frame_top = -1, frame_bottom = -1;
  for (int y = 0; y < img.h; ++y) {
    const uint32_t v = img.at(img.w / 3, y);
    if (((v >> 16) & 255) < 60 && ((v >> 8) & 255) < 60 && (v & 255) < 60) {
      if (frame_top < 0) frame_top = y;
      frame_bottom = y;
    }
  }
  ASSERT_GT(frame_bottom, frame_top + 100);
  EXPECT_NEAR(red_row, 0.5 * (frame_top + frame_bottom), 3.0);
  // The line spans the plot's width: red at a quarter and three quarters of the width on that row.
  EXPECT_TRUE(is_pure_red(img.at(img.w / 4, red_row)));
  EXPECT_TRUE(is_pure_red(img.at(3 * img.w / 4, red_row)));
}

TEST(Plot, ScatterEqualAspectAndLogAxesRender) {
  Plot p;
  p.equal_aspect = true;
  p.legend = LegendPosition::kTopLeft;
  Series a, b;
  a.label = "source";
  b.label = "target";
  a.style = b.style = SeriesStyle::kPoints;
  for (int i = 0; i < 200; ++i) {
    a.x.push_back(std::cos(i * 0.1) * 20), a.y.push_back(std::sin(i * 0.1) * 5);
    b.x.push_back(std::cos(i * 0.1) * 20 + 1), b.y.push_back(std::sin(i * 0.1) * 5);
  }
  p.series = {a, b};
  EXPECT_EQ(png_size(render_png(p)), std::make_pair(800u, 600u));

  Plot loss;
  loss.y.log_scale = true;
  Series s;
  s.label = "loss";
  for (int i = 1; i <= 50; ++i) s.x.push_back(i), s.y.push_back(10.0 / i);
  s.y[3] = std::nan("");  // a gap in the line, not an error
  loss.series = {s};
  EXPECT_EQ(png_size(render_png(loss)), std::make_pair(800u, 600u));
}

TEST(Plot, WritesFilesAtomically) {
  test::TempDir dir;
  write_png(dir.file("a.png"), line_plot());
  write_svg(dir.file("a.svg"), line_plot());
  EXPECT_EQ(png_size(test::read_bytes(dir.file("a.png"))), std::make_pair(800u, 600u));
  const std::string svg = test::read_bytes(dir.file("a.svg"));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_THROW(write_png(dir.file("missing/dir/a.png"), line_plot()), FileError);
}

TEST(Plot, BadInputThrows) {
  Plot p = line_plot();
  p.series[0].y.push_back(1);  // 2 x, 3 y
  EXPECT_THROW(render_png(p), Error);
  p = line_plot();
  p.x.min = 5, p.x.max = 5;
  EXPECT_THROW(render_png(p), Error);
  p = line_plot();
  p.y.log_scale = true;
  p.y.min = 0;
  EXPECT_THROW(render_png(p), Error);
  ImageOptions tiny;
  tiny.width_px = 4;
  EXPECT_THROW(render_png(line_plot(), tiny), Error);
  EXPECT_THROW(render_png_grid({}, 1), Error);
}

TEST(Plot, NiceTicks) {
  const std::vector<double> expected = {0, 0.2, 0.4, 0.6, 0.8, 1.0};
  const auto s = nice_ticks(0, 1, 5);
  ASSERT_EQ(s.size(), expected.size());
  for (std::size_t i = 0; i < s.size(); ++i) EXPECT_NEAR(s[i], expected[i], 1e-12);
  const auto t = nice_ticks(0, 5, 6);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_DOUBLE_EQ(t.front(), 0);
  EXPECT_DOUBLE_EQ(t.back(), 5);
  const auto u = nice_ticks(-0.03, 2.06, 6);
  EXPECT_DOUBLE_EQ(u.front(), 0);
  EXPECT_NEAR(u[1] - u[0], 0.5, 1e-12);
  EXPECT_TRUE(nice_ticks(1, 1).empty());
  for (std::size_t i = 0; i < 12; ++i) EXPECT_GE(palette_color(i).a, 1.0);
}

}  // namespace
}  // namespace hdmnet::viz
