#include "hdmnet/sim/bev.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"

namespace hdmnet::sim {

namespace {

// A perceptual-ish ramp (dark blue -> cyan -> yellow -> red) for height.
void colour(double t, double& r, double& g, double& b) {
  t = std::clamp(t, 0.0, 1.0);
  r = std::clamp(1.5 * t - 0.2, 0.0, 1.0);
  g = std::clamp(t < 0.6 ? 1.6 * t : 1.0 - 2.0 * (t - 0.6), 0.0, 1.0);
  b = std::clamp(1.0 - 1.8 * t, 0.0, 1.0) * 0.8 + 0.2;
}

cairo_status_t write_to_stream(void* closure, const unsigned char* data, unsigned int length) {
  auto* out = static_cast<std::ostream*>(closure);
  out->write(reinterpret_cast<const char*>(data), length);
  return out->good() ? CAIRO_STATUS_SUCCESS : CAIRO_STATUS_WRITE_ERROR;
}

}  // namespace

void write_bev_png(const std::string& path, const std::vector<std::pair<std::string, const PointCloud*>>& panels,
                   const BevOptions& o) {
  if (panels.empty()) throw Error("write_bev_png: no panels");
  if (o.panel_pixels < 64 || !(o.half_extent_m > 0)) throw Error("write_bev_png: invalid image size");
  const int P = o.panel_pixels, W = P * static_cast<int>(panels.size()), H = P + 30;
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, W, H), cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface.get()), cairo_destroy);
  cairo_t* c = cr.get();
  cairo_set_source_rgb(c, 0.05, 0.05, 0.07);
  cairo_paint(c);
  const double scale = P / (2.0 * o.half_extent_m);
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const double x0 = static_cast<double>(k) * P;
    const PointCloud& cloud = *panels[k].second;
    // Sort by height so that high points (walls, trees) are drawn over the ground.
    std::vector<std::size_t> order(cloud.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return cloud.xyz[a].z() < cloud.xyz[b].z(); });
    for (std::size_t i : order) {
      const auto& p = cloud.xyz[i];
      // x forward is up, y left is left.
      const double u = x0 + P / 2.0 - p.y() * scale, v = 30 + P / 2.0 - p.x() * scale;
      if (u < x0 || u >= x0 + P || v < 30 || v >= H) continue;
      double r, g, b;
      colour((p.z() - o.z_min_m) / (o.z_max_m - o.z_min_m), r, g, b);
      cairo_set_source_rgb(c, r, g, b);
      cairo_rectangle(c, u, v, 1.2, 1.2);
      cairo_fill(c);
    }
    cairo_set_source_rgb(c, 1, 1, 1);
    cairo_rectangle(c, x0 + P / 2.0 - 2, 30 + P / 2.0 - 4, 4, 8);  // the sensor
    cairo_fill(c);
    cairo_select_font_face(c, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(c, 16);
    cairo_move_to(c, x0 + 10, 21);
    cairo_show_text(c, panels[k].first.c_str());
    if (k > 0) {
      cairo_set_source_rgb(c, 0.5, 0.5, 0.5);
      cairo_rectangle(c, x0, 0, 1, H);
      cairo_fill(c);
    }
  }
  cairo_surface_flush(surface.get());
  io::AtomicFile file(path);
  if (cairo_surface_write_to_png_stream(surface.get(), write_to_stream, &file.stream()) != CAIRO_STATUS_SUCCESS)
    throw FileError(path, "cannot encode the PNG");
  file.commit();
}

}  // namespace hdmnet::sim
