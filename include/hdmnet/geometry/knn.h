// k-nearest-neighbour and radius search over large clouds: a nanoflann k-d tree over the cloud's points.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace hdmnet::geometry {

/// Neighbours of one query, sorted by ascending squared distance.
struct Neighbors {
  std::vector<uint32_t> indices;
  std::vector<float> sq_distances_m2;
};

/// A k-d tree over `points` (which must outlive the tree and stay unchanged). Queries are thread-safe.
class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3f>& points, int leaf_size = 16);
  ~KdTree();
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  std::size_t size() const;
  /// The min(k, size()) nearest points, ascending; the query itself is included when it is a tree point.
  Neighbors knn(const Eigen::Vector3f& query, std::size_t k) const;
  /// Every point within `radius_m` (distance < radius), ascending.
  Neighbors radius(const Eigen::Vector3f& query, float radius_m) const;
  /// The nearest point: (index, squared distance).
  std::pair<uint32_t, float> nearest(const Eigen::Vector3f& query) const;

  /// kNN for many queries: row-major [queries.size() x k] indices and squared distances, in `num_threads`
  /// threads (0 = hardware concurrency). k must not exceed size().
  void knn_batch(const std::vector<Eigen::Vector3f>& queries, std::size_t k, std::vector<uint32_t>& indices,
                 std::vector<float>& sq_distances_m2, int num_threads = 1) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hdmnet::geometry
