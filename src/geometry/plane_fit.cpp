#include "hdmnet/geometry/plane_fit.h"

#include <Eigen/Eigenvalues>

namespace hdmnet::geometry {

PlaneFit fit_plane(const std::vector<Eigen::Vector3f>& points, const std::vector<uint32_t>& indices) {
  PlaneFit f;
  for (uint32_t k : indices) f.centroid += points[k].cast<double>();
  f.centroid /= static_cast<double>(indices.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (uint32_t k : indices) {
    const Eigen::Vector3d d = points[k].cast<double>() - f.centroid;
    C += d * d.transpose();
  }
  f.normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0);
  return f;
}

}  // namespace hdmnet::geometry
