// Small plotting on Cairo: line and scatter plots with axes, ticks, labels, a legend and a grid, written as PNG (or
// SVG). Used for the recall curves of the paper's Fig. 3, training curves, and bird's-eye views of registrations
// (scatter series with equal_aspect). Cairo stays out of this header.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace hdmnet::viz {

/// sRGB components and alpha in [0, 1].
struct Color {
  double r = 0, g = 0, b = 0, a = 1;
};
/// The i-th colour of a ten-colour qualitative palette (matplotlib's "tab10"), cycling.
Color palette_color(std::size_t i);

enum class SeriesStyle {
  kLine,    ///< a polyline through the points in order; a non-finite point breaks the line
  kPoints,  ///< a dot per point (bird's-eye views of clouds)
};

struct Series {
  std::string label;  ///< shown in the legend; empty = not listed
  std::vector<double> x, y;
  SeriesStyle style = SeriesStyle::kLine;
  /// Colour; alpha < 0 (the default) means palette_color(index of this series).
  Color color{0, 0, 0, -1};
  double line_width_px = 2.0;
  bool dashed = false;
  double point_radius_px = 1.0;
};

struct Axis {
  std::string label;
  /// Range; NaN = from the data (with a little margin). Fixed ranges clip what falls outside.
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  bool log_scale = false;  ///< base-10 logarithmic (every value must then be > 0; others are skipped)
  /// Multiplies tick labels (e.g. 100 to label a 0-1 axis in percent); the data are not changed.
  double tick_label_scale = 1.0;
};

enum class LegendPosition { kNone, kTopLeft, kTopRight, kBottomLeft, kBottomRight };

struct Plot {
  std::string title;
  Axis x, y;
  std::vector<Series> series;
  LegendPosition legend = LegendPosition::kBottomRight;
  bool grid = true;
  /// One data unit has the same length on both axes (maps, bird's-eye views): the ranges grow to fit the frame.
  bool equal_aspect = false;
};

struct ImageOptions {
  int width_px = 800;
  int height_px = 600;
  double font_size_px = 14;
  Color background{1, 1, 1, 1};
};

/// PNG bytes of one plot. Throws hdmnet::Error on an invalid plot (mismatched x/y lengths, an empty or inverted
/// fixed range, a non-positive value range on a log axis, a size outside 16..16384 px).
std::string render_png(const Plot& plot, const ImageOptions& options = {});
/// Several plots on a grid of `columns` columns, each panel of options.width_px x options.height_px.
std::string render_png_grid(const std::vector<Plot>& plots, int columns, const ImageOptions& options = {});

/// Writes the PNG atomically (FileError on failure).
void write_png(const std::string& path, const Plot& plot, const ImageOptions& options = {});
void write_png_grid(const std::string& path, const std::vector<Plot>& plots, int columns,
                    const ImageOptions& options = {});
/// The same drawing as SVG, written atomically.
void write_svg(const std::string& path, const Plot& plot, const ImageOptions& options = {});

/// The pixel (x right, y down, from the image's top-left) where data point (x, y) lands in render_png(plot,
/// options): for tests that look at what was drawn, and for callers placing annotations.
std::pair<double, double> data_to_pixel(const Plot& plot, const ImageOptions& options, double x, double y);

/// Tick positions for [lo, hi]: "nice" steps of 1, 2 or 5 x 10^k, about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

}  // namespace hdmnet::viz
