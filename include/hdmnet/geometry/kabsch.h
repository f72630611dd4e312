// Weighted Kabsch / Umeyama without scale, in double precision (docs/design/model.md "Weighted Kabsch", paper eq. 1).
#pragma once

#include <string>
#include <vector>

#include "hdmnet/geometry/transform.h"

namespace hdmnet::geometry {

struct KabschResult {
  Transform T_target_source = Transform::Identity();
  bool valid = false;  ///< false when the problem was degenerate; T is then the identity
  std::string reason;  ///< why it is not valid
};

/// The rigid T minimising sum_i w_i |T x_i - y_i|^2. Weights are normalised to sum 1 (they must be >= 0 and
/// finite); R = V diag(1, 1, det(V U^T)) U^T, t = y_bar - R x_bar. Invalid (identity) when fewer than one point
/// carries weight or the weight sum is below `min_weight_sum`. Fewer than three non-collinear weighted points
/// leave the rotation about their line undetermined: the result is still a proper rotation that fits them.
KabschResult weighted_kabsch(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
                             const std::vector<double>& weights, double min_weight_sum = 1e-12);
/// Unweighted convenience overload.
KabschResult kabsch(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target);

}  // namespace hdmnet::geometry
