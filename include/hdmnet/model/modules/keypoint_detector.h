// Keypoint detector of one pyramid layer (docs/design/model.md "Keypoint detector", steps 1-7; RSKDD-Net / HRegNet).
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/shared_mlp.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

struct DetectorOutput {
  torch::Tensor keypoints;          ///< [B, M, 3] virtual points: attention-weighted sums of the neighbours
  torch::Tensor sigma;              ///< [B, M] uncertainty, > 0.001
  torch::Tensor attentive_feature;  ///< [B, C, M] next layer's input feature
  torch::Tensor embedding;          ///< [B, C, M, k] E, reused by the descriptor (its attentive map is E * a)
  torch::Tensor attention;          ///< [B, M, k] a
  torch::Tensor grouped;            ///< [B, C_in + 4, M, k] the grouped input, reused by the descriptor
};

class KeypointDetectorImpl : public torch::nn::Module {
 public:
  /// `in_features` = C_in of the layer's input (0 at layer 1); `weighted` = WFPS (layers 2-3) instead of FPS.
  KeypointDetectorImpl(const PyramidLayerOptions& layer, int in_features, bool weighted);
  /// xyz [B, N, 3]; features [B, C_in, N] (undefined at layer 1); input_sigma [B, N] for WFPS (undefined at layer 1).
  DetectorOutput forward(const torch::Tensor& xyz, const torch::Tensor& features, const torch::Tensor& input_sigma);

 private:
  PyramidLayerOptions layer_;
  int in_features_;
  bool weighted_;
  SharedMLP grouping_{nullptr};
  SharedMLP sigma_head_{nullptr};
};
TORCH_MODULE(KeypointDetector);

/// Steps 2 of the detector, shared with tests: for candidates [B, M, 3] group the k nearest of xyz [B, N, 3]
/// as [xyz - candidate, |xyz - candidate|, feature] -> ([B, 4 + C_in, M, k], neighbour xyz [B, M, k, 3]).
std::pair<torch::Tensor, torch::Tensor> group_neighbors(const torch::Tensor& candidates, const torch::Tensor& xyz,
                                                        const torch::Tensor& features, int64_t k);

}  // namespace hdmnet::model
