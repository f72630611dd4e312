// A plane fitted to some points of a cloud by principal components: the surface normal the verification's
// point-to-plane tests and the realism statistics' surface patches use.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace hdmnet::geometry {

struct PlaneFit {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< the least-variance direction (unit; its sign is arbitrary)
};

/// The plane through `points[indices]`: their centroid and the eigenvector of the smallest eigenvalue of their
/// scatter matrix. `indices` must not be empty.
PlaneFit fit_plane(const std::vector<Eigen::Vector3f>& points, const std::vector<uint32_t>& indices);

}  // namespace hdmnet::geometry
