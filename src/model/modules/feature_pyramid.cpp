#include "hdmnet/model/modules/feature_pyramid.h"

#include <ATen/record_function.h>

namespace hdmnet::model {

FeaturePyramidImpl::FeaturePyramidImpl(const HDMNetOptions& o) {
  int in_features = 0;
  for (std::size_t l = 0; l < 3; ++l) {
    const std::string n = std::to_string(l + 1);
    detectors_[l] = register_module("detector" + n, KeypointDetector(o.layers[l], in_features, /*weighted=*/l > 0));
    descriptors_[l] = register_module("descriptor" + n, Descriptor(o.layers[l], in_features));
    in_features = o.layers[l].feature_dim();
  }
}

PyramidOutput FeaturePyramidImpl::forward(const torch::Tensor& xyz) {
  PyramidOutput out;
  torch::Tensor points = xyz, features, sigma;
  // Named ranges for LibTorch's profiler (hdmnet train --profile-trace); free when no profiler runs.
  static const char* const kDetector[] = {"hdmnet::detector1", "hdmnet::detector2", "hdmnet::detector3"};
  static const char* const kDescriptor[] = {"hdmnet::descriptor1", "hdmnet::descriptor2", "hdmnet::descriptor3"};
  for (std::size_t l = 0; l < 3; ++l) {
    DetectorOutput d;
    {
      RECORD_USER_SCOPE(kDetector[l]);
      d = detectors_[l]->forward(points, features, sigma);
    }
    out[l].keypoints = d.keypoints;
    out[l].sigma = d.sigma;
    out[l].features = d.attentive_feature;
    {
      RECORD_USER_SCOPE(kDescriptor[l]);
      out[l].descriptors = descriptors_[l]->forward(d.grouped, d.embedding, d.attention);
    }
    points = d.keypoints;
    features = d.attentive_feature;
    sigma = d.sigma;
  }
  return out;
}

std::vector<torch::Tensor> FeaturePyramidImpl::detector_parameters() const {
  std::vector<torch::Tensor> p;
  for (const auto& d : detectors_)
    for (const auto& t : d->parameters()) p.push_back(t);
  return p;
}

std::vector<torch::Tensor> FeaturePyramidImpl::descriptor_parameters() const {
  std::vector<torch::Tensor> p;
  for (const auto& d : descriptors_)
    for (const auto& t : d->parameters()) p.push_back(t);
  return p;
}

}  // namespace hdmnet::model
