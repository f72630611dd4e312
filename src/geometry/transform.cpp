#include "hdmnet/geometry/transform.h"

#include <Eigen/SVD>
#include <cmath>
#include <sstream>

#include "hdmnet/core/error.h"

namespace hdmnet::geometry {

Transform transform_from_3x4(const std::array<double, 12>& r) {
  Transform T = Transform::Identity();
  T.linear() << r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10];
  T.translation() << r[3], r[7], r[11];
  return T;
}

std::array<double, 12> transform_to_3x4(const Transform& T) {
  const auto& R = T.linear();
  const auto& t = T.translation();
  return {R(0, 0), R(0, 1), R(0, 2), t(0), R(1, 0), R(1, 1), R(1, 2), t(1), R(2, 0), R(2, 1), R(2, 2), t(2)};
}

Transform transform_from_matrix(const Eigen::Matrix4d& M, const std::string& what, double tol) {
  if (!M.allFinite()) throw Error(what + ": the matrix has non-finite entries");
  const Eigen::RowVector4d last = M.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tol) {
    std::ostringstream s;
    s << what << ": the last row must be 0 0 0 1, got " << last;
    throw Error(s.str());
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > tol || std::abs(R.determinant() - 1.0) > tol) {
    std::ostringstream s;
    s << what << ": the 3x3 block is not a rotation (|RtR - I| = " << orth << ", det = " << R.determinant() << ")";
    throw Error(s.str());
  }
  Transform T = Transform::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

Transform orthonormalized(const Transform& T) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  Transform out = T;
  out.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  return out;
}

PointCloud transformed(const PointCloud& cloud, const Transform& T) {
  PointCloud out = cloud;
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  for (auto& p : out.xyz) p = R * p + t;
  return out;
}

Eigen::Matrix3d rotation_from_ypr(double yaw, double pitch, double roll) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace hdmnet::geometry
