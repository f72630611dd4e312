// One soft-matching step (docs/design/model.md "Soft matching"), shared by the coarse and fine registration:
// per-candidate features -> MLP -> (optional hierarchical mask) -> attention over the k candidates -> virtual
// correspondences and confidences.
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/shared_mlp.h"

namespace hdmnet::model {

/// A keypoint set in channels-last layout, as the matching consumes it.
struct PointSet {
  torch::Tensor xyz;    ///< [B, N, 3]
  torch::Tensor desc;   ///< [B, N, C]
  torch::Tensor sigma;  ///< [B, N]
};

/// Candidate features (docs/design/model.md "Candidate features") for source i and its candidates j = idx[i, :]:
/// F_G = [y_j - x_i, |y_j - x_i|, x_i, y_j] (10), F_D = [d_i, d_j, sigma_i, sigma_j] (2C + 2), then `extra`
/// [B, N, k, E] (similarity features) if defined. Returns ([B, 12 + 2C + E, N, k], candidate xyz [B, N, k, 3]).
std::pair<torch::Tensor, torch::Tensor> candidate_features(const PointSet& source, const PointSet& candidates,
                                                           const torch::Tensor& idx, const torch::Tensor& extra);

struct SoftMatchingResult {
  torch::Tensor attention;       ///< [B, N, k] softmax over the candidates
  torch::Tensor correspondence;  ///< [B, N, 3] sum_k attention * candidate xyz
  torch::Tensor features;        ///< [B, W, N] attention-weighted sum over k of the MLP features
  torch::Tensor confidence;      ///< [B, N] sigmoid of the confidence head (if the step has one)
};

class SoftMatchingImpl : public torch::nn::Module {
 public:
  /// in_channels: feature width; width: the 3-layer MLP's width; confidence: build the confidence head;
  /// mask_hidden > 0: build the mask MLP (Conv1d 1 -> mask_hidden, ReLU, -> width, sigmoid;
  /// docs/design/model.md "Fine registration" step 2).
  SoftMatchingImpl(int in_channels, int width, bool confidence, int mask_hidden);
  /// features [B, F, N, k], candidate_xyz [B, N, k, 3], mask_input [B, 1, N] (upsampled coarser confidences) or
  /// undefined for no mask.
  SoftMatchingResult forward(const torch::Tensor& features, const torch::Tensor& candidate_xyz,
                             const torch::Tensor& mask_input);

 private:
  SharedMLP mlp_{nullptr};
  SharedMLP confidence_head_{nullptr};
  torch::nn::Sequential mask_{nullptr};
};
TORCH_MODULE(SoftMatching);

}  // namespace hdmnet::model
