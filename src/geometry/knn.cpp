#include "hdmnet/geometry/knn.h"

#include <nanoflann.hpp>
#include <thread>

#include "hdmnet/core/error.h"

namespace hdmnet::geometry {

namespace {
// nanoflann's dataset adaptor over a vector of Vector3f.
struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>& pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const { return pts[i][static_cast<int>(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3, uint32_t>;
}  // namespace

struct KdTree::Impl {
  CloudAdaptor adaptor;
  Tree tree;
  Impl(const std::vector<Eigen::Vector3f>& p, int leaf)
      : adaptor{p}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(leaf))) {
    tree.buildIndex();
  }
};

KdTree::KdTree(const std::vector<Eigen::Vector3f>& points, int leaf_size) {
  if (points.empty()) throw Error("KdTree: cannot build a tree over an empty cloud");
  impl_ = std::make_unique<Impl>(points, leaf_size);
}
KdTree::~KdTree() = default;

std::size_t KdTree::size() const { return impl_->adaptor.pts.size(); }

Neighbors KdTree::knn(const Eigen::Vector3f& query, std::size_t k) const {
  k = std::min(k, size());
  Neighbors nb;
  nb.indices.resize(k);
  nb.sq_distances_m2.resize(k);
  const std::size_t found = impl_->tree.knnSearch(query.data(), k, nb.indices.data(), nb.sq_distances_m2.data());
  nb.indices.resize(found);
  nb.sq_distances_m2.resize(found);
  return nb;
}

Neighbors KdTree::radius(const Eigen::Vector3f& query, float radius_m) const {
  std::vector<std::pair<uint32_t, float>> matches;
  nanoflann::SearchParams params;
  params.sorted = true;
  // nanoflann's L2 adaptor compares squared distances.
  impl_->tree.radiusSearch(query.data(), radius_m * radius_m, matches, params);
  Neighbors nb;
  nb.indices.reserve(matches.size());
  nb.sq_distances_m2.reserve(matches.size());
  for (const auto& [i, d] : matches) {
    nb.indices.push_back(i);
    nb.sq_distances_m2.push_back(d);
  }
  return nb;
}

std::pair<uint32_t, float> KdTree::nearest(const Eigen::Vector3f& query) const {
  uint32_t i = 0;
  float d = 0.f;
  impl_->tree.knnSearch(query.data(), 1, &i, &d);
  return {i, d};
}

void KdTree::knn_batch(const std::vector<Eigen::Vector3f>& queries, std::size_t k, std::vector<uint32_t>& indices,
                       std::vector<float>& sq_distances_m2, int num_threads) const {
  if (k == 0 || k > size())
    throw Error("KdTree::knn_batch: k = " + std::to_string(k) + " but the tree has " + std::to_string(size()) +
                " points");
  const std::size_t m = queries.size();
  indices.resize(m * k);
  sq_distances_m2.resize(m * k);
  auto work = [&](std::size_t begin, std::size_t end) {
    for (std::size_t q = begin; q < end; ++q)
      impl_->tree.knnSearch(queries[q].data(), k, indices.data() + q * k, sq_distances_m2.data() + q * k);
  };
  std::size_t threads =
      num_threads > 0 ? static_cast<std::size_t>(num_threads) : std::max(1u, std::thread::hardware_concurrency());
  threads = std::min(threads, std::max<std::size_t>(1, m / 256));
  if (threads <= 1) {
    work(0, m);
    return;
  }
  std::vector<std::thread> pool;
  const std::size_t chunk = (m + threads - 1) / threads;
  for (std::size_t t = 0; t < threads; ++t)
    pool.emplace_back(work, std::min(m, t * chunk), std::min(m, (t + 1) * chunk));
  for (auto& th : pool) th.join();
}

}  // namespace hdmnet::geometry
