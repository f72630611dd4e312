#include "hdmnet/viz/plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cstdio>
#include <memory>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"

namespace hdmnet::viz {

Color palette_color(std::size_t i) {
  static const Color kTab10[] = {{0.122, 0.467, 0.706}, {1.000, 0.498, 0.055}, {0.173, 0.627, 0.173},
                                 {0.839, 0.153, 0.157}, {0.580, 0.404, 0.741}, {0.549, 0.337, 0.294},
                                 {0.890, 0.467, 0.761}, {0.498, 0.498, 0.498}, {0.737, 0.741, 0.133},
                                 {0.090, 0.745, 0.812}};
  return kTab10[i % 10];
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  // Multiples k * step (not a running sum, which drifts): 0.6, not 0.6000000000000001.
  const long k0 = static_cast<long>(std::ceil(lo / step - 1e-9)), k1 = static_cast<long>(std::floor(hi / step + 1e-9));
  for (long k = k0; k <= k1; ++k) {
    const double t = static_cast<double>(k) * step;
    ticks.push_back(mag >= 1 ? t : std::round(t / mag) * mag);
  }
  return ticks;
}

namespace {

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using ContextPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

cairo_status_t append_to_string(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

void set_color(cairo_t* cr, const Color& c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }

// One axis' mapping from data to pixels.
struct Scale {
  double lo = 0, hi = 1;  // data range (log10 of it on a log axis)
  double p0 = 0, p1 = 1;  // pixel positions of lo and hi
  bool log = false;
  bool valid(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double data(double v) const { return log ? std::log10(v) : v; }
  double px(double v) const { return p0 + (data(v) - lo) / (hi - lo) * (p1 - p0); }
};

// The range an axis shows: fixed where given, else the data's with a 3% margin.
std::pair<double, double> axis_range(const Axis& axis, const std::vector<Series>& series, bool is_x,
                                     const std::string& name) {
  const bool fixed_lo = std::isfinite(axis.min), fixed_hi = std::isfinite(axis.max);
  if (fixed_lo && fixed_hi && !(axis.max > axis.min))
    throw Error("plot: " + name + " axis range is empty or inverted: [" + std::to_string(axis.min) + ", " +
                std::to_string(axis.max) + "]");
  if (axis.log_scale && ((fixed_lo && axis.min <= 0) || (fixed_hi && axis.max <= 0)))
    throw Error("plot: " + name + " axis is logarithmic but its fixed range is not positive");
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& s : series)
    for (double v : is_x ? s.x : s.y)
      if (std::isfinite(v) && (!axis.log_scale || v > 0)) {
        const double d = axis.log_scale ? std::log10(v) : v;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
  if (!std::isfinite(lo)) lo = 0, hi = 1;  // no data: a unit range
  if (hi == lo) {
    const double pad = std::abs(lo) > 0 ? 0.1 * std::abs(lo) : 0.5;
    lo -= pad, hi += pad;
  } else {
    const double pad = 0.03 * (hi - lo);
    lo -= pad, hi += pad;
  }
  if (fixed_lo) lo = axis.log_scale ? std::log10(axis.min) : axis.min;
  if (fixed_hi) hi = axis.log_scale ? std::log10(axis.max) : axis.max;
  if (!(hi > lo)) hi = lo + 1;  // one end fixed beyond the data
  return {lo, hi};
}

std::string format_tick(double v, double step) {
  const int decimals = step > 0 ? std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9))) : 0;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals, 10), v);
  return buf;
}

// Ticks in data units (not log10) with their labels.
struct Tick {
  double value;
  std::string label;
};
std::vector<Tick> make_ticks(const Axis& axis, double lo, double hi, int target) {
  std::vector<Tick> out;
  if (axis.log_scale) {
    const int e0 = static_cast<int>(std::ceil(lo - 1e-9)), e1 = static_cast<int>(std::floor(hi + 1e-9));
    std::vector<double> mult = {1.0};
    if (e1 - e0 < 2) mult = {1.0, 2.0, 5.0};
    for (int e = e0 - 1; e <= e1; ++e)
      for (double m : mult) {
        const double v = m * std::pow(10.0, e);
        const double d = std::log10(v);
        if (d < lo - 1e-9 || d > hi + 1e-9) continue;
        char buf[48];
        std::snprintf(buf, sizeof buf, "%g", v * axis.tick_label_scale);
        out.push_back({v, buf});
      }
    return out;
  }
  const std::vector<double> ticks = nice_ticks(lo, hi, target);
  const double step = ticks.size() > 1 ? (ticks[1] - ticks[0]) * std::abs(axis.tick_label_scale) : 1.0;
  for (double t : ticks) out.push_back({t, format_tick(t * axis.tick_label_scale, step)});
  return out;
}

double text_width(cairo_t* cr, const std::string& s) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  return e.x_advance;
}

void draw_text(cairo_t* cr, const std::string& s, double x, double y, double align_x, double align_y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_font_extents_t f;
  cairo_font_extents(cr, &f);
  // align_x: 0 left, 0.5 centre, 1 right of x; align_y: 0 top, 0.5 middle, 1 bottom of y (on the font's box).
  cairo_move_to(cr, x - align_x * e.x_advance, y + f.ascent - align_y * (f.ascent + f.descent));
  cairo_show_text(cr, s.c_str());
}

void check_plot(const Plot& plot) {
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const Series& s = plot.series[i];
    if (s.x.size() != s.y.size())
      throw Error("plot: series " + std::to_string(i) + " ('" + s.label + "') has " + std::to_string(s.x.size()) +
                  " x values but " + std::to_string(s.y.size()) + " y values");
    if (!(s.line_width_px > 0) || !(s.point_radius_px > 0))
      throw Error("plot: series '" + s.label + "' needs a positive line width and point radius");
  }
}

void check_size(int w, int h) {
  if (w < 16 || h < 16 || w > 16384 || h > 16384)
    throw Error("plot: image size must be within 16..16384 px, got " + std::to_string(w) + " x " + std::to_string(h));
}

// Where the plot area lies in a w x h panel and which data ranges it shows (text widths need `cr`'s font).
struct Layout {
  double left, top, pw, ph;
  Scale sx, sy;
};
Layout compute_layout(cairo_t* cr, const Plot& plot, double w, double h, const ImageOptions& o) {
  const double fs = o.font_size_px;
  auto [xlo, xhi] = axis_range(plot.x, plot.series, true, "x");
  auto [ylo, yhi] = axis_range(plot.y, plot.series, false, "y");
  const auto yticks_guess = make_ticks(plot.y, ylo, yhi, 6);
  double ylabel_w = 0;
  for (const auto& t : yticks_guess) ylabel_w = std::max(ylabel_w, text_width(cr, t.label));

  const double left = 12 + (plot.y.label.empty() ? 0 : fs * 1.6) + ylabel_w + 8;
  const double right = 20;
  const double top = plot.title.empty() ? 16 : fs * 2.4;
  const double bottom = 12 + fs * 1.4 + (plot.x.label.empty() ? 0 : fs * 1.6);
  const double pw = w - left - right, ph = h - top - bottom;
  if (pw < 10 || ph < 10) throw Error("plot: image too small for its labels");

  if (plot.equal_aspect && !plot.x.log_scale && !plot.y.log_scale) {
    // Grow the range of the axis with fewer pixels per unit so that both have the same scale.
    const double sx = pw / (xhi - xlo), sy = ph / (yhi - ylo);
    if (sx > sy) {
      const double c = 0.5 * (xlo + xhi), half = 0.5 * pw / sy;
      xlo = c - half, xhi = c + half;
    } else {
      const double c = 0.5 * (ylo + yhi), half = 0.5 * ph / sx;
      ylo = c - half, yhi = c + half;
    }
  }
  return {left,
          top,
          pw,
          ph,
          Scale{xlo, xhi, left, left + pw, plot.x.log_scale},
          Scale{ylo, yhi, top + ph, top, plot.y.log_scale}};
}

void set_font(cairo_t* cr, const ImageOptions& o) {
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, o.font_size_px);
}

// The grid lines at the ticks (when the plot has a grid), in light grey.
void draw_grid(cairo_t* cr, const Plot& plot, const Layout& l, const std::vector<Tick>& xticks,
               const std::vector<Tick>& yticks) {
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  const Scale sx = l.sx, sy = l.sy;
  cairo_set_line_width(cr, 1.0);
  if (plot.grid) {
    cairo_set_source_rgba(cr, 0.85, 0.85, 0.85, 1);
    for (const auto& t : xticks) {
      const double x = std::round(sx.px(t.value)) + 0.5;
      cairo_move_to(cr, x, top);
      cairo_line_to(cr, x, top + ph);
    }
    for (const auto& t : yticks) {
      const double y = std::round(sy.px(t.value)) + 0.5;
      cairo_move_to(cr, left, y);
      cairo_line_to(cr, left + pw, y);
    }
    cairo_stroke(cr);
  }
}

// Every series, clipped to the plot area: lines (broken at values off the axes) or points.
void draw_series(cairo_t* cr, const Plot& plot, const Layout& l) {
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  const Scale sx = l.sx, sy = l.sy;
  cairo_save(cr);
  cairo_rectangle(cr, left, top, pw, ph);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const Series& s = plot.series[i];
    set_color(cr, s.color.a < 0 ? palette_color(i) : s.color);
    if (s.style == SeriesStyle::kPoints) {
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        if (!sx.valid(s.x[k]) || !sy.valid(s.y[k])) continue;
        cairo_new_sub_path(cr);
        cairo_arc(cr, sx.px(s.x[k]), sy.px(s.y[k]), s.point_radius_px, 0, 2 * M_PI);
      }
      cairo_fill(cr);
      continue;
    }
    cairo_set_line_width(cr, s.line_width_px);
    const double dash[] = {6.0, 4.0};
    cairo_set_dash(cr, dash, s.dashed ? 2 : 0, 0);
    bool pen_down = false;
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (!sx.valid(s.x[k]) || !sy.valid(s.y[k])) {
        pen_down = false;
        continue;
      }
      if (pen_down)
        cairo_line_to(cr, sx.px(s.x[k]), sy.px(s.y[k]));
      else
        cairo_move_to(cr, sx.px(s.x[k]), sy.px(s.y[k]));
      pen_down = true;
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  cairo_restore(cr);
}

// The frame of the plot area, its ticks and their labels.
void draw_frame(cairo_t* cr, const Layout& l, const std::vector<Tick>& xticks, const std::vector<Tick>& yticks) {
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  const Scale sx = l.sx, sy = l.sy;
  cairo_set_source_rgba(cr, 0, 0, 0, 1);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, std::round(left) + 0.5, std::round(top) + 0.5, std::round(pw), std::round(ph));
  cairo_stroke(cr);
  for (const auto& t : xticks) {
    const double x = std::round(sx.px(t.value)) + 0.5;
    cairo_move_to(cr, x, top + ph);
    cairo_line_to(cr, x, top + ph + 5);
    cairo_stroke(cr);
    draw_text(cr, t.label, x, top + ph + 7, 0.5, 0);
  }
  for (const auto& t : yticks) {
    const double y = std::round(sy.px(t.value)) + 0.5;
    cairo_move_to(cr, left - 5, y);
    cairo_line_to(cr, left, y);
    cairo_stroke(cr);
    draw_text(cr, t.label, left - 7, y, 1, 0.5);
  }
}

// The axis labels and the title.
void draw_labels(cairo_t* cr, const Plot& plot, const Layout& l, double h, double fs) {
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  if (!plot.x.label.empty()) draw_text(cr, plot.x.label, left + pw / 2, h - 8, 0.5, 1);
  if (!plot.y.label.empty()) {
    cairo_save(cr);
    cairo_translate(cr, 10, top + ph / 2);
    cairo_rotate(cr, -M_PI / 2);
    draw_text(cr, plot.y.label, 0, 0, 0.5, 0);
    cairo_restore(cr);
  }
  if (!plot.title.empty()) {
    cairo_save(cr);
    cairo_set_font_size(cr, fs * 1.15);
    draw_text(cr, plot.title, left + pw / 2, fs * 0.6, 0.5, 0);
    cairo_restore(cr);
  }
}

// The legend box of the labelled series, in the corner the plot asks for.
void draw_legend(cairo_t* cr, const Plot& plot, const Layout& l, double fs) {
  const double left = l.left, top = l.top, pw = l.pw, ph = l.ph;
  std::vector<std::size_t> listed;
  for (std::size_t i = 0; i < plot.series.size(); ++i)
    if (!plot.series[i].label.empty()) listed.push_back(i);
  if (plot.legend != LegendPosition::kNone && !listed.empty()) {
    double lw = 0;
    for (std::size_t i : listed) lw = std::max(lw, text_width(cr, plot.series[i].label));
    const double row = fs * 1.4, sample = 28, pad = 8;
    const double bw = pad + sample + 6 + lw + pad, bh = pad + row * static_cast<double>(listed.size()) + pad - 4;
    const bool at_left = plot.legend == LegendPosition::kTopLeft || plot.legend == LegendPosition::kBottomLeft;
    const bool at_top = plot.legend == LegendPosition::kTopLeft || plot.legend == LegendPosition::kTopRight;
    const double bx = at_left ? left + 10 : left + pw - 10 - bw;
    const double by = at_top ? top + 10 : top + ph - 10 - bh;
    cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
    cairo_rectangle(cr, bx, by, bw, bh);
    cairo_fill_preserve(cr);
    cairo_set_source_rgba(cr, 0.6, 0.6, 0.6, 1);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
    for (std::size_t k = 0; k < listed.size(); ++k) {
      const Series& s = plot.series[listed[k]];
      const double cy = by + pad + row * (static_cast<double>(k) + 0.5) - 2;
      set_color(cr, s.color.a < 0 ? palette_color(listed[k]) : s.color);
      if (s.style == SeriesStyle::kPoints) {
        cairo_arc(cr, bx + pad + sample / 2, cy, std::max(3.0, s.point_radius_px), 0, 2 * M_PI);
        cairo_fill(cr);
      } else {
        const double dash[] = {6.0, 4.0};
        cairo_set_dash(cr, dash, s.dashed ? 2 : 0, 0);
        cairo_set_line_width(cr, s.line_width_px);
        cairo_move_to(cr, bx + pad, cy);
        cairo_line_to(cr, bx + pad + sample, cy);
        cairo_stroke(cr);
        cairo_set_dash(cr, nullptr, 0, 0);
      }
      cairo_set_source_rgba(cr, 0, 0, 0, 1);
      draw_text(cr, s.label, bx + pad + sample + 6, cy, 0, 0.5);
    }
  }
}

// Draws `plot` into the rectangle (0, 0, w, h) of `cr`.
void draw_plot(cairo_t* cr, const Plot& plot, double w, double h, const ImageOptions& o) {
  check_plot(plot);
  const double fs = o.font_size_px;
  set_font(cr, o);

  set_color(cr, o.background);
  cairo_rectangle(cr, 0, 0, w, h);
  cairo_fill(cr);

  const Layout layout = compute_layout(cr, plot, w, h, o);
  const auto xticks = make_ticks(plot.x, layout.sx.lo, layout.sx.hi, std::max(2, static_cast<int>(layout.pw / 90)));
  const auto yticks = make_ticks(plot.y, layout.sy.lo, layout.sy.hi, std::max(2, static_cast<int>(layout.ph / 60)));
  draw_grid(cr, plot, layout, xticks, yticks);
  draw_series(cr, plot, layout);
  draw_frame(cr, layout, xticks, yticks);
  draw_labels(cr, plot, layout, h, fs);
  draw_legend(cr, plot, layout, fs);
}

void check_status(cairo_t* cr, const char* what) {
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
    throw Error(std::string("plot: cairo failed while ") + what + ": " + cairo_status_to_string(cairo_status(cr)));
}

std::string encode_png(cairo_surface_t* surface) {
  std::string bytes;
  const cairo_status_t st = cairo_surface_write_to_png_stream(surface, append_to_string, &bytes);
  if (st != CAIRO_STATUS_SUCCESS) throw Error(std::string("plot: PNG encoding failed: ") + cairo_status_to_string(st));
  return bytes;
}

}  // namespace

std::pair<double, double> data_to_pixel(const Plot& plot, const ImageOptions& o, double x, double y) {
  check_plot(plot);
  check_size(o.width_px, o.height_px);
  // A 1x1 surface: only its font metrics matter for the layout.
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, 1, 1), cairo_surface_destroy);
  ContextPtr cr(cairo_create(surface.get()), cairo_destroy);
  set_font(cr.get(), o);
  const Layout layout = compute_layout(cr.get(), plot, o.width_px, o.height_px, o);
  return {layout.sx.px(x), layout.sy.px(y)};
}

std::string render_png(const Plot& plot, const ImageOptions& o) { return render_png_grid({plot}, 1, o); }

std::string render_png_grid(const std::vector<Plot>& plots, int columns, const ImageOptions& o) {
  if (plots.empty()) throw Error("plot: nothing to draw (no plots)");
  if (columns < 1) throw Error("plot: columns must be >= 1, got " + std::to_string(columns));
  check_size(o.width_px, o.height_px);
  const int cols = std::min<int>(columns, static_cast<int>(plots.size()));
  const int rows = (static_cast<int>(plots.size()) + cols - 1) / cols;
  check_size(o.width_px * cols, o.height_px * rows);
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, o.width_px * cols, o.height_px * rows),
                     cairo_surface_destroy);
  ContextPtr cr(cairo_create(surface.get()), cairo_destroy);
  for (std::size_t i = 0; i < plots.size(); ++i) {
    cairo_save(cr.get());
    cairo_translate(cr.get(), static_cast<double>((static_cast<int>(i) % cols) * o.width_px),
                    static_cast<double>((static_cast<int>(i) / cols) * o.height_px));
    draw_plot(cr.get(), plots[i], o.width_px, o.height_px, o);
    cairo_restore(cr.get());
  }
  check_status(cr.get(), "drawing");
  cairo_surface_flush(surface.get());
  return encode_png(surface.get());
}

void write_png(const std::string& path, const Plot& plot, const ImageOptions& o) {
  io::write_file_atomically(path, render_png(plot, o));
}

void write_png_grid(const std::string& path, const std::vector<Plot>& plots, int columns, const ImageOptions& o) {
  io::write_file_atomically(path, render_png_grid(plots, columns, o));
}

void write_svg(const std::string& path, const Plot& plot, const ImageOptions& o) {
  check_size(o.width_px, o.height_px);
  std::string bytes;
  {
    SurfacePtr surface(cairo_svg_surface_create_for_stream(append_to_string, &bytes, o.width_px, o.height_px),
                       cairo_surface_destroy);
    ContextPtr cr(cairo_create(surface.get()), cairo_destroy);
    draw_plot(cr.get(), plot, o.width_px, o.height_px, o);
    check_status(cr.get(), "drawing");
    cairo_surface_finish(surface.get());  // flushes the SVG into `bytes`
  }
  io::write_file_atomically(path, bytes);
}

}  // namespace hdmnet::viz
