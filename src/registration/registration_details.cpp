#include "hdmnet/registration/registration_details.h"

#include <algorithm>
#include <numeric>

#include "hdmnet/geometry/knn.h"

namespace hdmnet {

LayerDiagnostics diagnose_layers(const RegistrationDetails& d, const Transform& T_gt, double radius_m, int top) {
  LayerDiagnostics out;
  const Eigen::Matrix3f R = T_gt.linear().cast<float>();
  const Eigen::Vector3f t = T_gt.translation().cast<float>();
  for (std::size_t l = 0; l < 3; ++l) {
    out.layer_errors[l] = geometry::evaluate_pair(d.layer_T_target_source[l], T_gt);
    const auto& src = d.source_keypoints[l];
    const auto& tgt = d.target_keypoints[l];
    if (src.empty() || tgt.empty()) continue;
    const geometry::KdTree tree(tgt);
    std::size_t repeated = 0;
    for (const auto& p : src) repeated += tree.nearest(R * p + t).second < radius_m * radius_m;
    out.repeatability[l] = static_cast<double>(repeated) / static_cast<double>(src.size());
  }
  std::vector<std::size_t> order(d.coarse_matches.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return d.coarse_matches[a].confidence > d.coarse_matches[b].confidence;
  });
  out.coarse_top = std::min<int>(top, static_cast<int>(order.size()));
  for (int i = 0; i < out.coarse_top; ++i) {
    const KeypointMatch& m = d.coarse_matches[order[static_cast<std::size_t>(i)]];
    out.coarse_top_inliers += (m.target - T_gt * m.source).norm() < radius_m;
  }
  return out;
}

}  // namespace hdmnet
