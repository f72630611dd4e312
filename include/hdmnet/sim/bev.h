// Bird's-eye images of scans (Cairo): panels side by side, each a top view with x (forward) up, points coloured
// by height, for a quick look at what the simulator produces next to real scans.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::sim {

struct BevOptions {
  double half_extent_m = 50.0;  ///< each panel shows [-half, half] in x and y around the sensor
  int panel_pixels = 800;
  double z_min_m = -2.5, z_max_m = 4.0;  ///< colour range of the height
};

/// Writes a PNG (atomically) with one panel per (title, cloud). Throws hdmnet::FileError on failure.
void write_bev_png(const std::string& path, const std::vector<std::pair<std::string, const PointCloud*>>& panels,
                   const BevOptions& options = {});

}  // namespace hdmnet::sim
