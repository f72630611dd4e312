#include "hdmnet/sim/realism.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "hdmnet/core/error.h"
#include "hdmnet/geometry/knn.h"
#include "hdmnet/geometry/plane_fit.h"
#include "hdmnet/geometry/preprocess.h"

namespace hdmnet::sim {

namespace {

double elevation_deg(const Eigen::Vector3f& p) { return std::atan2(p.z(), std::hypot(p.x(), p.y())) * 180.0 / M_PI; }

// Ring segments of a cloud stored ring by ring: each ring runs counter-clockwise from azimuth 0, so the azimuth in
// [0, 2 pi) drops by more than pi where the next ring starts. A segment needs some points (stray points near
// azimuth 0 are no ring). Returns the segments' first indices and the cloud's size.
std::vector<std::size_t> ring_starts(const PointCloud& cloud) {
  std::vector<std::size_t> starts{0};
  double prev = -1.0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    double az = std::atan2(p.y(), p.x());
    if (az < 0) az += 2.0 * M_PI;
    if (prev >= 0.0 && prev - az > M_PI && i - starts.back() >= 100) starts.push_back(i);
    prev = az;
  }
  starts.push_back(cloud.size());
  return starts;
}

// Fewer segments than beams (rings without returns): the segments, in order, on strictly increasing beams by their
// median elevation (far points first: near ones are biased by the emitters' offsets), by dynamic programming.
std::vector<int> match_segments(const PointCloud& cloud, const std::vector<std::size_t>& starts,
                                const std::vector<double>& elevations_deg) {
  const std::size_t S = starts.size() - 1, B = elevations_deg.size();
  std::vector<double> el(S);
  for (std::size_t k = 0; k < S; ++k) {
    std::vector<double> far, all;
    for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) {
      const auto& p = cloud.xyz[i];
      all.push_back(elevation_deg(p));
      if (std::hypot(p.x(), p.y()) > 8.0) far.push_back(all.back());
    }
    auto& v = far.size() >= 20 ? far : all;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    el[k] = v[v.size() / 2];
  }
  const double inf = std::numeric_limits<double>::infinity();
  // cost[k][b]: best total error with segment k on beam b.
  std::vector<std::vector<double>> cost(S, std::vector<double>(B, inf));
  std::vector<std::vector<int>> from(S, std::vector<int>(B, -1));
  for (std::size_t b = 0; b < B; ++b) cost[0][b] = std::abs(el[0] - elevations_deg[b]);
  for (std::size_t k = 1; k < S; ++k) {
    double best = inf;
    int arg = -1;
    for (std::size_t b = 1; b < B; ++b) {
      if (cost[k - 1][b - 1] < best) {
        best = cost[k - 1][b - 1];
        arg = static_cast<int>(b - 1);
      }
      if (arg >= 0) {
        cost[k][b] = best + std::abs(el[k] - elevations_deg[b]);
        from[k][b] = arg;
      }
    }
  }
  std::vector<int> seg_beam(S);
  int b = static_cast<int>(std::min_element(cost[S - 1].begin(), cost[S - 1].end()) - cost[S - 1].begin());
  for (std::size_t k = S; k-- > 0;) {
    seg_beam[k] = b;
    b = from[k][static_cast<std::size_t>(b)];
  }
  return seg_beam;
}

}  // namespace

std::vector<int> recover_beams(const PointCloud& cloud, int num_beams, const std::vector<double>& elevations_deg) {
  std::vector<int> beam(cloud.size(), 0);
  if (cloud.has_ring()) {
    for (std::size_t i = 0; i < cloud.size(); ++i) beam[i] = cloud.ring[i];
    return beam;
  }
  if (cloud.empty()) return beam;
  const std::vector<std::size_t> starts = ring_starts(cloud);
  const std::size_t S = starts.size() - 1;
  const bool table = static_cast<int>(elevations_deg.size()) == num_beams;
  if (table && (static_cast<int>(S) > num_beams || 2 * static_cast<int>(S) < num_beams)) {
    // Not stored ring by ring: in random order (more segments than beams) or column by column, as nuScenes sweeps
    // are (one or two segments: the azimuth wraps once a sweep). Each point to the beam of the nearest table
    // elevation, which the beams' spacing (>= 1/3 deg) leaves unambiguous beyond a few metres.
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const double e = elevation_deg(cloud.xyz[i]);
      const auto nearest = std::min_element(elevations_deg.begin(), elevations_deg.end(),
                                            [e](double a, double b) { return std::abs(e - a) < std::abs(e - b); });
      beam[i] = static_cast<int>(nearest - elevations_deg.begin());
    }
    return beam;
  }
  std::vector<int> seg_beam(S);
  if (static_cast<int>(S) == num_beams) {
    for (std::size_t k = 0; k < S; ++k) seg_beam[k] = static_cast<int>(k);
  } else {
    if (!table)
      throw Error("recover_beams: found " + std::to_string(S) + " ring segments for " + std::to_string(num_beams) +
                  " beams and cannot match them by elevation");
    seg_beam = match_segments(cloud, starts, elevations_deg);
  }
  for (std::size_t k = 0; k < S; ++k)
    for (std::size_t i = starts[k]; i < starts[k + 1]; ++i) beam[i] = seg_beam[k];
  return beam;
}

namespace {

enum class Surface { kWall, kGround };

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Plane fits on patches of one surface kind (see SurfaceNoise). Walls: normal within 10 deg of horizontal, centre
// 5-20 m away; road: normal within 10 deg of vertical, below the ground height, 4-12 m away. A patch counts when
// at least 3 rings hold at least 4 of its points each (two parallel rings always fit a plane exactly) and its
// residuals stay under 0.1 m RMS (edges, corners and foliage are not surfaces).
SurfaceNoise surface_noise(const PointCloud& cloud, const std::vector<int>& beam, const geometry::KdTree& tree,
                           const RealismOptions& o, Surface kind) {
  std::vector<double> noise, offset;
  for (std::size_t c = 0; c < cloud.size(); c += std::max<std::size_t>(1, o.patch_stride)) {
    const Eigen::Vector3f& q = cloud.xyz[c];
    const double d = std::hypot(q.x(), q.y());
    if (kind == Surface::kWall ? (d < 5.0 || d > 20.0) : (d < 4.0 || d > 12.0 || q.z() >= o.ground_z_max_m)) continue;
    const geometry::Neighbors nb = tree.radius(q, static_cast<float>(o.patch_radius_m));
    if (nb.indices.size() < 12) continue;
    const geometry::PlaneFit plane = geometry::fit_plane(cloud.xyz, nb.indices);
    const Eigen::Vector3d &n = plane.normal, &mean = plane.centroid;
    const double cos10 = std::cos(10.0 * M_PI / 180.0);
    if (kind == Surface::kWall ? std::abs(n.z()) > std::sin(10.0 * M_PI / 180.0) : std::abs(n.z()) < cos10) continue;
    std::map<int, std::vector<double>> by_ring;
    double sq = 0.0;
    for (uint32_t i : nb.indices) {
      const double r = n.dot(cloud.xyz[i].cast<double>() - mean);
      by_ring[beam[i]].push_back(r);
      sq += r * r;
    }
    if (std::sqrt(sq / static_cast<double>(nb.indices.size())) > 0.1) continue;
    double spread = 0.0, offsets = 0.0;
    std::size_t spread_n = 0, rings = 0;
    for (const auto& [ring, res] : by_ring) {
      if (res.size() < 4) continue;
      double m = 0.0;
      for (double r : res) m += r;
      m /= static_cast<double>(res.size());
      for (double r : res) spread += (r - m) * (r - m);
      spread_n += res.size() - 1;
      offsets += m * m;
      ++rings;
    }
    if (rings < 3) continue;
    noise.push_back(std::sqrt(spread / static_cast<double>(spread_n)));
    offset.push_back(std::sqrt(offsets / static_cast<double>(rings)));
  }
  return {noise.size(), median_of(noise), median_of(offset)};
}

}  // namespace

ScanStats compute_scan_stats(const PointCloud& full_cloud, const std::vector<double>& elevations_deg,
                             const RealismOptions& o) {
  if (o.range_edges_m.size() < 2) throw Error("compute_scan_stats: need at least two range bin edges");
  // The points from min_range_m on: a copy only when the option is set.
  PointCloud beyond;
  if (o.min_range_m > 0.0) {
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < full_cloud.size(); ++i)
      if (full_cloud.xyz[i].cast<double>().norm() >= o.min_range_m) kept.push_back(i);
    beyond = full_cloud.select(kept);
  }
  const PointCloud& cloud = o.min_range_m > 0.0 ? beyond : full_cloud;
  ScanStats s;
  s.points = cloud.size();
  s.range_share.assign(o.range_edges_m.size() - 1, 0.0);
  s.points_per_beam.assign(static_cast<std::size_t>(o.num_beams), 0.0);
  if (cloud.empty()) return s;
  std::vector<double> ranges;
  ranges.reserve(cloud.size());
  std::size_t ground = 0;
  for (const auto& p : cloud.xyz) {
    const double r = p.cast<double>().norm();
    ranges.push_back(r);
    const auto it = std::upper_bound(o.range_edges_m.begin(), o.range_edges_m.end(), r);
    const std::ptrdiff_t bin = (it - o.range_edges_m.begin()) - 1;
    if (bin >= 0 && bin < static_cast<std::ptrdiff_t>(s.range_share.size()))
      s.range_share[static_cast<std::size_t>(bin)] += 1.0;
    if (p.z() < o.ground_z_max_m) ++ground;
  }
  for (auto& v : s.range_share) v /= static_cast<double>(cloud.size());
  s.ground_share = static_cast<double>(ground) / static_cast<double>(cloud.size());
  std::sort(ranges.begin(), ranges.end());
  s.min_range_m = ranges.front();
  s.median_range_m = ranges[ranges.size() / 2];
  const std::vector<int> beam = recover_beams(cloud, o.num_beams, elevations_deg);
  for (int b : beam)
    if (b >= 0 && b < o.num_beams) s.points_per_beam[static_cast<std::size_t>(b)] += 1.0;
  {
    const geometry::KdTree full(cloud.xyz);
    s.wall = surface_noise(cloud, beam, full, o, Surface::kWall);
    s.ground = surface_noise(cloud, beam, full, o, Surface::kGround);
  }
  if (cloud.has_intensity()) {
    double sum = 0;
    for (float v : cloud.intensity) sum += v;
    s.intensity_mean = sum / static_cast<double>(cloud.size());
  }
  const PointCloud vox = voxel_downsample(cloud, o.voxel_size_m, geometry::VoxelMode::kFirstPoint);
  s.voxels = vox.size();
  if (vox.size() >= 2) {
    geometry::KdTree tree(vox.xyz);
    std::vector<uint32_t> idx;
    std::vector<float> d2;
    tree.knn_batch(vox.xyz, 2, idx, d2, 1);
    std::vector<double> nn(vox.size());
    double sum = 0;
    for (std::size_t i = 0; i < vox.size(); ++i) {
      nn[i] = std::sqrt(static_cast<double>(d2[2 * i + 1]));
      sum += nn[i];
    }
    s.nn_mean_m = sum / static_cast<double>(vox.size());
    std::nth_element(nn.begin(), nn.begin() + static_cast<std::ptrdiff_t>(nn.size() / 2), nn.end());
    s.nn_median_m = nn[nn.size() / 2];
  }
  return s;
}

ScanStats mean_stats(const std::vector<ScanStats>& scans) {
  if (scans.empty()) throw Error("mean_stats: no scans");
  ScanStats m = scans.front();
  const double n = static_cast<double>(scans.size());
  double points = 0, voxels = 0;
  m.range_share.assign(m.range_share.size(), 0.0);
  m.points_per_beam.assign(m.points_per_beam.size(), 0.0);
  m.ground_share = m.nn_mean_m = m.nn_median_m = m.intensity_mean = m.min_range_m = m.median_range_m = 0.0;
  m.wall = m.ground = SurfaceNoise{};
  for (const auto& s : scans) {
    points += static_cast<double>(s.points);
    voxels += static_cast<double>(s.voxels);
    for (std::size_t k = 0; k < m.range_share.size(); ++k) m.range_share[k] += s.range_share[k] / n;
    for (std::size_t k = 0; k < m.points_per_beam.size(); ++k) m.points_per_beam[k] += s.points_per_beam[k] / n;
    m.ground_share += s.ground_share / n;
    m.nn_mean_m += s.nn_mean_m / n;
    m.nn_median_m += s.nn_median_m / n;
    m.intensity_mean += s.intensity_mean / n;
    m.min_range_m += s.min_range_m / n;
    m.median_range_m += s.median_range_m / n;
    for (auto [mine, theirs] : {std::pair{&m.wall, &s.wall}, std::pair{&m.ground, &s.ground}}) {
      mine->patches += theirs->patches;  // a total here; a mean per scan below
      mine->ring_noise_m += theirs->ring_noise_m / n;
      mine->ring_offset_m += theirs->ring_offset_m / n;
    }
  }
  for (SurfaceNoise* sn : {&m.wall, &m.ground})
    sn->patches = static_cast<std::size_t>(std::lround(static_cast<double>(sn->patches) / n));
  m.points = static_cast<std::size_t>(std::lround(points / n));
  m.voxels = static_cast<std::size_t>(std::lround(voxels / n));
  return m;
}

std::string format_realism_report(const ScanStats& a, const std::string& an, const ScanStats& b, const std::string& bn,
                                  const RealismOptions& o) {
  std::string out;
  char buf[256];
  auto row = [&](const std::string& name, const std::string& va, const std::string& vb) {
    out += "| " + name + " | " + va + " | " + vb + " |\n";
  };
  auto num = [](double v, const char* fmt) {
    char t[64];
    std::snprintf(t, sizeof t, fmt, v);
    return std::string(t);
  };
  out += "| statistic | " + an + " | " + bn + " |\n|---|---|---|\n";
  row("points per scan", num(static_cast<double>(a.points), "%.0f"), num(static_cast<double>(b.points), "%.0f"));
  row("points after 0.3 m voxels", num(static_cast<double>(a.voxels), "%.0f"),
      num(static_cast<double>(b.voxels), "%.0f"));
  row("NN spacing after voxels, mean (m)", num(a.nn_mean_m, "%.3f"), num(b.nn_mean_m, "%.3f"));
  row("NN spacing after voxels, median (m)", num(a.nn_median_m, "%.3f"), num(b.nn_median_m, "%.3f"));
  std::snprintf(buf, sizeof buf, "ground share (z < %.2f m)", o.ground_z_max_m);
  row(buf, num(100 * a.ground_share, "%.1f%%"), num(100 * b.ground_share, "%.1f%%"));
  row("median range (m)", num(a.median_range_m, "%.1f"), num(b.median_range_m, "%.1f"));
  row("min range (m)", num(a.min_range_m, "%.2f"), num(b.min_range_m, "%.2f"));
  row("mean intensity", num(a.intensity_mean, "%.3f"), num(b.intensity_mean, "%.3f"));
  for (std::size_t k = 0; k + 1 < o.range_edges_m.size(); ++k) {
    std::snprintf(buf, sizeof buf, "range %g-%g m", o.range_edges_m[k], o.range_edges_m[k + 1]);
    row(buf, num(100 * a.range_share[k], "%.1f%%"), num(100 * b.range_share[k], "%.1f%%"));
  }
  auto mm = [&](double v) { return num(1000.0 * v, "%.1f"); };
  row("walls 5-20 m: noise along a ring (mm)", mm(a.wall.ring_noise_m), mm(b.wall.ring_noise_m));
  row("walls 5-20 m: offset between rings (mm)", mm(a.wall.ring_offset_m), mm(b.wall.ring_offset_m));
  row("road 4-12 m: noise along a ring (mm)", mm(a.ground.ring_noise_m), mm(b.ground.ring_noise_m));
  row("road 4-12 m: offset between rings (mm)", mm(a.ground.ring_offset_m), mm(b.ground.ring_offset_m));
  row("surface patches per scan (walls / road)",
      num(static_cast<double>(a.wall.patches), "%.0f") + " / " + num(static_cast<double>(a.ground.patches), "%.0f"),
      num(static_cast<double>(b.wall.patches), "%.0f") + " / " + num(static_cast<double>(b.ground.patches), "%.0f"));
  // Points per beam in groups of 8 beams (highest first), as the mean per beam of each group.
  const std::size_t nb = a.points_per_beam.size();
  for (std::size_t g = 0; g < nb; g += 8) {
    double sa = 0, sb = 0;
    const std::size_t e = std::min(nb, g + 8);
    for (std::size_t k = g; k < e; ++k) {
      sa += a.points_per_beam[k];
      sb += k < b.points_per_beam.size() ? b.points_per_beam[k] : 0.0;
    }
    std::snprintf(buf, sizeof buf, "points per beam, beams %zu-%zu", g, e - 1);
    row(buf, num(sa / static_cast<double>(e - g), "%.0f"), num(sb / static_cast<double>(e - g), "%.0f"));
  }
  return out;
}

}  // namespace hdmnet::sim
