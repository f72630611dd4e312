// Rigid transforms, named by frames: T_target_source maps points from the source frame into the target frame
// (p_target = T_target_source * p_source).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>

#include "hdmnet/geometry/point_cloud.h"

namespace hdmnet::geometry {

using Transform = Eigen::Isometry3d;

/// From the 12 numbers of a 3x4 row-major [R | t] (KITTI poses, HRegNet pair lists).
Transform transform_from_3x4(const std::array<double, 12>& rows);
std::array<double, 12> transform_to_3x4(const Transform& T);

/// From a 4x4 matrix whose last row must be (0 0 0 1) within `tol` and whose rotation must be orthonormal with
/// determinant +1 within `tol`; throws hdmnet::Error otherwise (naming `what`).
Transform transform_from_matrix(const Eigen::Matrix4d& M, const std::string& what = "matrix", double tol = 1e-4);

/// Projects the 3x3 block onto the nearest rotation (SVD); used after text round trips of 9 decimals.
Transform orthonormalized(const Transform& T);

/// Returns T * cloud (points only; attributes copied).
PointCloud transformed(const PointCloud& cloud, const Transform& T);

/// Rotation from yaw (z), pitch (y), roll (x) in radians: R = Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Matrix3d rotation_from_ypr(double yaw, double pitch, double roll);

}  // namespace hdmnet::geometry

namespace hdmnet {
/// The pose type of every layer and of the method API (T_target_source), so hdmnet:: names it too.
using geometry::Transform;
}  // namespace hdmnet
