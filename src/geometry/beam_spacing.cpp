// The vertical spacing of a scan's beams (include/hdmnet/geometry/beam_spacing.h).
#include "hdmnet/geometry/beam_spacing.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hdmnet::geometry {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

double median(std::vector<double>& v) {
  if (v.empty()) return kNaN;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

double beam_spacing_deg(const PointCloud& scan) {
  // Columns 0.4 deg wide: a few firings of each beam (0.1-0.35 deg apart in azimuth on the usual sensors), so that
  // each beam that returned is in the column, and narrow enough that one beam's returns keep one elevation.
  constexpr int kColumns = 900;
  // Beyond 3 m (the vehicle's own body and the emitters' height offsets bend the near returns' elevations), within
  // 80 m (the far returns are few and noisy).
  constexpr double kMinRange = 3.0, kMaxRange = 80.0;
  // Gaps below this are returns of one beam (one beam's elevation varies a little with range when its emitter sits
  // above the sensor's origin); above the largest, beams are missing between the two returns.
  constexpr double kSameBeamDeg = 0.1, kMaxGapDeg = 6.0;
  constexpr std::size_t kMinReturns = 2000;

  std::vector<std::vector<float>> columns(kColumns);
  std::size_t returns = 0;
  for (const Eigen::Vector3f& p : scan.xyz) {
    const double rho = std::hypot(static_cast<double>(p.x()), static_cast<double>(p.y()));
    if (!(rho >= kMinRange && rho <= kMaxRange)) continue;
    const double azimuth = std::atan2(static_cast<double>(p.y()), static_cast<double>(p.x()));  // [-pi, pi]
    int c = static_cast<int>((azimuth + M_PI) / (2 * M_PI) * kColumns);
    c = std::clamp(c, 0, kColumns - 1);
    columns[static_cast<std::size_t>(c)].push_back(
        static_cast<float>(std::atan2(static_cast<double>(p.z()), rho) * kRadToDeg));
    ++returns;
  }
  if (returns < kMinReturns) return kNaN;
  std::vector<double> gaps;
  for (auto& column : columns) {
    std::sort(column.begin(), column.end());
    for (std::size_t i = 1; i < column.size(); ++i) {
      const double gap = static_cast<double>(column[i]) - static_cast<double>(column[i - 1]);
      if (gap >= kSameBeamDeg && gap <= kMaxGapDeg) gaps.push_back(gap);
    }
  }
  return median(gaps);
}

double beam_spacing_deg(std::vector<double> elevations_deg) {
  if (elevations_deg.size() < 2) return kNaN;
  std::sort(elevations_deg.begin(), elevations_deg.end());
  std::vector<double> gaps;
  for (std::size_t i = 1; i < elevations_deg.size(); ++i) gaps.push_back(elevations_deg[i] - elevations_deg[i - 1]);
  return median(gaps);
}

}  // namespace hdmnet::geometry
