// The vertical spacing of a spinning LiDAR's beams, as a raw scan shows it: what tells a 64-beam scan (KITTI's
// HDL-64E, beams about 0.4 deg apart) from a 32-beam (nuScenes' HDL-32E, 1.33 deg) or a 16-beam one (VLP-16, 2 deg),
// so that a model made for one sensor can say when it is given another's scans.
#pragma once

#include <vector>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::geometry {

/// The median angle between vertically neighbouring beams in a raw scan in its sensor's frame (z up): in narrow
/// azimuth columns, the returns' elevations are sorted and the gaps between neighbouring beams taken (gaps under
/// 0.1 deg are returns of one beam). A scan voxelised at 0.3 m keeps its spacing; a cloud not in its sensor's frame
/// (a map, merged scans) has none to show, and gives a meaningless value. NaN for fewer than 2,000 returns 3-80 m
/// away, or no column with two beams.
double beam_spacing_deg(const PointCloud& scan);

/// The median gap between adjacent elevations of a beam table (any order; NaN for fewer than two beams).
double beam_spacing_deg(std::vector<double> elevations_deg);

}  // namespace hdmnet::geometry
