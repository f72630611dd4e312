// The siamese feature pyramid (docs/design/model.md "Feature pyramid"): three detector + descriptor layers, shared by
// both clouds.
#pragma once

#include <torch/torch.h>

#include <array>

#include "hdmnet/model/modules/descriptor.h"
#include "hdmnet/model/modules/keypoint_detector.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

struct PyramidLevel {
  torch::Tensor keypoints;    ///< [B, M, 3]
  torch::Tensor sigma;        ///< [B, M]
  torch::Tensor descriptors;  ///< [B, D, M]
  torch::Tensor features;     ///< [B, C, M] attentive features (the next layer's input)
};
using PyramidOutput = std::array<PyramidLevel, 3>;

class FeaturePyramidImpl : public torch::nn::Module {
 public:
  explicit FeaturePyramidImpl(const HDMNetOptions& options);
  /// xyz [B, N, 3] -> the three levels (index 0 = layer 1, the densest).
  PyramidOutput forward(const torch::Tensor& xyz);

  /// The detectors' parameters (frozen in training stages 1b and 2, docs/design/model.md "Training stages") and the
  /// descriptors'.
  std::vector<torch::Tensor> detector_parameters() const;
  std::vector<torch::Tensor> descriptor_parameters() const;

 private:
  std::array<KeypointDetector, 3> detectors_{nullptr, nullptr, nullptr};
  std::array<Descriptor, 3> descriptors_{nullptr, nullptr, nullptr};
};
TORCH_MODULE(FeaturePyramid);

}  // namespace hdmnet::model
