// CPU kNN over raw clouds: the core's nanoflann k-d tree, one per batch item, queries in parallel.
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <vector>

#include "hdmnet/geometry/knn.h"
#include "hdmnet/model/ops/knn.h"

namespace hdmnet::model::ops::cpu {

std::pair<torch::Tensor, torch::Tensor> knn_kdtree(const torch::Tensor& query, const torch::Tensor& ref, int64_t k) {
  const int64_t B = query.size(0), M = query.size(1), N = ref.size(1);
  auto dist = torch::empty({B, M, k}, torch::kFloat);
  auto idx = torch::empty({B, M, k}, torch::kLong);
  for (int64_t b = 0; b < B; ++b) {
    // Eigen::Vector3f is 12 packed bytes: the [N, 3] tensor is already an array of them.
    const auto* rp = reinterpret_cast<const Eigen::Vector3f*>(ref[b].data_ptr<float>());
    const std::vector<Eigen::Vector3f> points(rp, rp + N);
    const geometry::KdTree tree(points);
    const auto* qp = reinterpret_cast<const Eigen::Vector3f*>(query[b].data_ptr<float>());
    float* D = dist[b].data_ptr<float>();
    int64_t* I = idx[b].data_ptr<int64_t>();
    at::parallel_for(0, M, 64, [&](int64_t m0, int64_t m1) {
      std::vector<uint32_t> tmp_i;
      std::vector<float> tmp_d;
      const std::vector<Eigen::Vector3f> queries(qp + m0, qp + m1);
      tree.knn_batch(queries, static_cast<std::size_t>(k), tmp_i, tmp_d, 1);
      for (std::size_t j = 0; j < tmp_i.size(); ++j) {
        I[m0 * k + static_cast<int64_t>(j)] = tmp_i[j];
        D[m0 * k + static_cast<int64_t>(j)] = tmp_d[j];
      }
    });
  }
  return {dist, idx};
}

}  // namespace hdmnet::model::ops::cpu
