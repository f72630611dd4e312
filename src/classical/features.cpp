#include "hdmnet/classical/features.h"

#include <string>

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/pipelines/registration/Feature.h>
#include <nanoflann.hpp>

#include "hdmnet/core/error.h"
#include "open3d_util.h"

namespace hdmnet {

using namespace classical_detail;

namespace {
void check_fpfh_options(const FpfhOptions& o) {
  check_positive(o.normals_radius_m, "FPFH normals_radius_m");
  check_positive(o.feature_radius_m, "FPFH feature_radius_m");
  if (o.normals_max_nn < 3 || o.feature_max_nn < 3)
    throw Error("FPFH normals_max_nn and feature_max_nn must be at least 3");
}
}  // namespace

Eigen::MatrixXd compute_fpfh(const PointCloud& cloud, const FpfhOptions& o) {
  check_fpfh_options(o);
  const ScopedOpenMPThreads threads(o.num_threads);
  auto pcd = to_open3d(cloud, "FPFH input cloud");
  return std::move(classical_detail::fpfh(*pcd, o)->data_);
}

namespace classical_detail {
std::shared_ptr<open3d::pipelines::registration::Feature> fpfh(open3d::geometry::PointCloud& cloud,
                                                               const FpfhOptions& o) {
  check_fpfh_options(o);
  estimate_normals(cloud, o.normals_radius_m, o.normals_max_nn);
  return open3d::pipelines::registration::ComputeFPFHFeature(
      cloud, open3d::geometry::KDTreeSearchParamHybrid(o.feature_radius_m, o.feature_max_nn));
}
}  // namespace classical_detail

namespace {
// A k-d tree over the columns of a D x N descriptor matrix, in float (halves the memory traffic of Open3D's double
// tree; FPFH bins are percentages, far from float's precision limits).
struct FeatureAdaptor {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic> data;  // D x N, column-major: a column is contiguous
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(data.cols()); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const {
    return data(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};
using FeatureTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FeatureAdaptor>,
                                                        FeatureAdaptor, -1, uint32_t>;

// Nearest column of `data` for every column of `queries`.
std::vector<uint32_t> nearest_columns(const Eigen::MatrixXd& data, const Eigen::MatrixXd& queries, float eps) {
  FeatureAdaptor adaptor{data.cast<float>()};
  FeatureTree tree(static_cast<int>(data.rows()), adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  const Eigen::MatrixXf q = queries.cast<float>();
  std::vector<uint32_t> nn(static_cast<std::size_t>(q.cols()));
  const nanoflann::SearchParams params(32, eps, false);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < q.cols(); ++i) {
    uint32_t index = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float, uint32_t> result(1);
    result.init(&index, &d2);
    tree.findNeighbors(result, q.col(i).data(), params);
    nn[static_cast<std::size_t>(i)] = index;
  }
  return nn;
}
}  // namespace

std::vector<FeatureMatch> match_features(const Eigen::MatrixXd& source_features, const Eigen::MatrixXd& target_features,
                                         const FeatureMatchOptions& o) {
  if (source_features.cols() == 0 || target_features.cols() == 0)
    throw Error("feature matching needs descriptors on both sides, got " + std::to_string(source_features.cols()) +
                " source and " + std::to_string(target_features.cols()) + " target columns");
  if (source_features.rows() != target_features.rows())
    throw Error("feature dimensions differ: source " + std::to_string(source_features.rows()) + ", target " +
                std::to_string(target_features.rows()));
  if (!source_features.allFinite() || !target_features.allFinite())
    throw Error("feature matching: descriptors contain NaN or infinite values");

  if (!(o.search_eps >= 0))
    throw Error("feature matching search_eps must be >= 0, got " + std::to_string(o.search_eps));
  const ScopedOpenMPThreads threads(o.num_threads);
  const auto eps = static_cast<float>(o.search_eps);

  const std::vector<uint32_t> s2t = nearest_columns(target_features, source_features, eps);
  std::vector<FeatureMatch> all;
  all.reserve(s2t.size());
  for (std::size_t i = 0; i < s2t.size(); ++i) all.push_back({static_cast<uint32_t>(i), s2t[i]});
  if (!o.mutual) return all;

  const std::vector<uint32_t> t2s = nearest_columns(source_features, target_features, eps);
  std::vector<FeatureMatch> mutual;
  for (const auto& m : all)
    if (t2s[m.target] == m.source) mutual.push_back(m);
  return mutual.size() >= o.min_mutual_matches ? mutual : all;
}

}  // namespace hdmnet
