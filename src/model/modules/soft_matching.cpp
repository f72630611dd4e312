#include "hdmnet/model/modules/soft_matching.h"

#include "hdmnet/model/ops/attention_pool.h"
#include "hdmnet/model/ops/gather.h"
#include "hdmnet/model/ops/max_over.h"

namespace hdmnet::model {

std::pair<torch::Tensor, torch::Tensor> candidate_features(const PointSet& source, const PointSet& candidates,
                                                           const torch::Tensor& idx, const torch::Tensor& extra) {
  const int64_t k = idx.size(2);
  const auto cand_xyz = ops::gather_points(candidates.xyz, idx);                    // [B, N, k, 3]
  const auto cand_desc = ops::gather_points(candidates.desc, idx);                  // [B, N, k, C]
  const auto cand_sigma = ops::gather_points(candidates.sigma.unsqueeze(-1), idx);  // [B, N, k, 1]
  const auto src_xyz = source.xyz.unsqueeze(2).expand({-1, -1, k, -1});
  const auto rel = cand_xyz - src_xyz;
  std::vector<torch::Tensor> parts = {rel,
                                      rel.norm(2, -1, true),
                                      src_xyz,
                                      cand_xyz,
                                      source.desc.unsqueeze(2).expand({-1, -1, k, -1}),
                                      cand_desc,
                                      source.sigma.unsqueeze(-1).unsqueeze(-1).expand({-1, -1, k, 1}),
                                      cand_sigma};
  if (extra.defined()) parts.push_back(extra);
  return {torch::cat(parts, -1).permute({0, 3, 1, 2}).contiguous(), cand_xyz};
}

SoftMatchingImpl::SoftMatchingImpl(int in_channels, int width, bool confidence, int mask_hidden) {
  // Matching MLPs are heads: biased 1x1 convs with BN and ReLU (docs/design/model.md "Conventions").
  mlp_ = register_module("mlp", SharedMLP(SharedMLPOptions{in_channels, {width, width, width}, true, true}));
  if (confidence)
    confidence_head_ =
        register_module("confidence_head", SharedMLP(SharedMLPOptions{width, {width, width, 1}, true, false}));
  if (mask_hidden > 0) {
    // No BatchNorm here (docs/design/model.md "Fine registration": Conv1d 1 -> 32, ReLU, -> C_mlp, sigmoid).
    auto seq =
        torch::nn::Sequential(torch::nn::Conv1d(torch::nn::Conv1dOptions(1, mask_hidden, 1)), torch::nn::ReLU(),
                              torch::nn::Conv1d(torch::nn::Conv1dOptions(mask_hidden, width, 1)), torch::nn::Sigmoid());
    mask_ = register_module("mask", seq);
  }
}

SoftMatchingResult SoftMatchingImpl::forward(const torch::Tensor& features, const torch::Tensor& candidate_xyz,
                                             const torch::Tensor& mask_input) {
  auto f = mlp_->forward(features);  // [B, W, N, k]
  if (mask_input.defined()) {
    TORCH_CHECK(!mask_.is_empty(), "SoftMatching: a mask input was given but the step has no mask MLP");
    f = f * mask_->forward(mask_input).unsqueeze(-1);  // per-channel mask before the channel max
  }
  SoftMatchingResult r;
  r.attention = torch::softmax(ops::max_over(f, 1), -1);                  // [B, N, k]
  r.correspondence = (r.attention.unsqueeze(-1) * candidate_xyz).sum(2);  // [B, N, 3]
  r.features = ops::attention_pool(f, r.attention);                       // [B, W, N]
  if (!confidence_head_.is_empty()) r.confidence = torch::sigmoid(confidence_head_->forward(r.features)).squeeze(1);
  return r;
}

}  // namespace hdmnet::model
