#include "hdmnet/model/modules/keypoint_detector.h"

#include "hdmnet/model/ops/attention_pool.h"
#include "hdmnet/model/ops/gather.h"
#include "hdmnet/model/ops/knn.h"
#include "hdmnet/model/ops/max_over.h"
#include "hdmnet/model/ops/sampling.h"

namespace hdmnet::model {

std::pair<torch::Tensor, torch::Tensor> group_neighbors(const torch::Tensor& candidates, const torch::Tensor& xyz,
                                                        const torch::Tensor& features, int64_t k) {
  auto idx = ops::knn(candidates, xyz, k).second;  // [B, M, k]
  auto neighbors = ops::gather_points(xyz, idx);   // [B, M, k, 3]
  auto rel = neighbors - candidates.unsqueeze(2);
  std::vector<torch::Tensor> parts = {rel, rel.norm(2, -1, true)};
  if (features.defined()) parts.push_back(ops::gather_points(features.transpose(1, 2), idx));  // [B, M, k, C]
  return {torch::cat(parts, -1).permute({0, 3, 1, 2}).contiguous(), neighbors};
}

KeypointDetectorImpl::KeypointDetectorImpl(const PyramidLayerOptions& layer, int in_features, bool weighted)
    : layer_(layer), in_features_(in_features), weighted_(weighted) {
  grouping_ = register_module("grouping", SharedMLP(SharedMLPOptions{in_features + 4, layer.grouping_mlp}));
  const int C = layer.feature_dim();
  // Step 7: two [Conv1d(C -> C) + BN + ReLU], then Conv1d(C -> 1); softplus + 0.001 keeps sigma positive.
  sigma_head_ = register_module("sigma_head", SharedMLP(SharedMLPOptions{C, {C, C, 1}, true, false}));
}

DetectorOutput KeypointDetectorImpl::forward(const torch::Tensor& xyz, const torch::Tensor& features,
                                             const torch::Tensor& input_sigma) {
  TORCH_CHECK(xyz.dim() == 3 && xyz.size(2) == 3, "KeypointDetector: xyz should be [B, N, 3], got ", xyz.sizes());
  TORCH_CHECK(in_features_ == 0 || (features.defined() && features.size(1) == in_features_),
              "KeypointDetector: expected ", in_features_, " input feature channels");
  // Step 1: candidates by FPS (layer 1) or WFPS (layers 2-3).
  const auto cand_idx = weighted_ ? ops::weighted_farthest_point_sample(xyz, input_sigma, layer_.num_keypoints)
                                  : ops::farthest_point_sample(xyz, layer_.num_keypoints);
  const auto candidates = ops::gather_points(xyz, cand_idx);  // [B, M, 3]
  // Step 2: group the k nearest neighbours of each candidate in the layer's full input.
  auto [grouped, neighbors] = group_neighbors(candidates, xyz, features, layer_.k);
  // Steps 3-4: embedding and attention over the k neighbours.
  const auto E = grouping_->forward(grouped);              // [B, C, M, k]
  const auto a = torch::softmax(ops::max_over(E, 1), -1);  // [B, M, k]
  DetectorOutput out;
  out.keypoints = (a.unsqueeze(-1) * neighbors).sum(2);  // step 5
  out.attentive_feature = ops::attention_pool(E, a);     // step 6
  out.embedding = E;
  out.attention = a;
  out.sigma = torch::softplus(sigma_head_->forward(out.attentive_feature)).squeeze(1) + 0.001;  // step 7
  out.grouped = grouped;
  return out;
}

}  // namespace hdmnet::model
