#include "hdmnet/geometry/kabsch.h"

#include <Eigen/SVD>
#include <cmath>

#include "hdmnet/core/error.h"

namespace hdmnet::geometry {

KabschResult weighted_kabsch(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target,
                             const std::vector<double>& weights, double min_weight_sum) {
  if (source.size() != target.size() || source.size() != weights.size())
    throw Error("weighted_kabsch: " + std::to_string(source.size()) + " source points, " +
                std::to_string(target.size()) + " target points and " + std::to_string(weights.size()) +
                " weights; they must match");
  KabschResult result;
  double sum = 0.0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!std::isfinite(weights[i]) || weights[i] < 0.0)
      throw Error("weighted_kabsch: weight " + std::to_string(i) + " is " + std::to_string(weights[i]) +
                  "; weights must be finite and non-negative");
    if (!source[i].allFinite() || !target[i].allFinite())
      throw Error("weighted_kabsch: point pair " + std::to_string(i) + " has a non-finite coordinate");
    sum += weights[i];
  }
  if (source.empty() || !(sum > min_weight_sum)) {
    result.reason = source.empty() ? "no correspondences" : "the weights sum to zero";
    return result;
  }
  // Weighted centroids, then the cross-covariance H = sum w (x - x_bar)(y - y_bar)^T (eq. 1).
  Eigen::Vector3d xbar = Eigen::Vector3d::Zero(), ybar = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i) {
    xbar += weights[i] * source[i];
    ybar += weights[i] * target[i];
  }
  xbar /= sum;
  ybar /= sum;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < source.size(); ++i)
    H += (weights[i] / sum) * (source[i] - xbar) * (target[i] - ybar).transpose();

  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;  // reflection guard
  const Eigen::Matrix3d R = V * D * U.transpose();
  if (!R.allFinite()) {
    result.reason = "the SVD failed";
    return result;
  }
  result.T_target_source.linear() = R;
  result.T_target_source.translation() = ybar - R * xbar;
  result.valid = true;
  return result;
}

KabschResult kabsch(const std::vector<Eigen::Vector3d>& source, const std::vector<Eigen::Vector3d>& target) {
  return weighted_kabsch(source, target, std::vector<double>(source.size(), 1.0));
}

}  // namespace hdmnet::geometry
