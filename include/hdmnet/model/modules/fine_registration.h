// Fine registration at layers 2 and 1 with the hierarchical mask (docs/design/model.md "Fine registration").
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/coarse_registration.h"
#include "hdmnet/model/modules/soft_matching.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

class FineRegistrationImpl : public torch::nn::Module {
 public:
  /// `layer` = 0 (layer 1) or 1 (layer 2): its descriptor width C gives the MLP width 2C.
  FineRegistrationImpl(const HDMNetOptions& options, int layer);
  /// source / target keypoints of this layer; `previous` = the coarser layer's step (cumulative R, t; its source
  /// keypoints and confidences for the mask). Returns the cumulative T_l = dT_l * T_{l+1}.
  /// `view_limit` [B] (radians; undefined: none, as trained): the Kabsch step leaves out the source keypoints that,
  /// moved by the coarser estimate, the target sensor would see above this elevation (see top_of_view), unless that
  /// would leave out half of the layer's confidence or more.
  RegistrationStep forward(const PointSet& source, const PointSet& target, const RegistrationStep& previous,
                           const torch::Tensor& view_limit = {});

 private:
  HDMNetOptions options_;
  SoftMatching matching_{nullptr};
};
TORCH_MODULE(FineRegistration);

/// The top of a scan's view: per cloud of xyz [B, N, 3] (in its sensor's frame, z up), the elevation (radians) that
/// `quantile` of its points more than `min_range_m` away horizontally lie below; NaN where none is that far. Above
/// it the sensor has no returns, so a source keypoint the target sees there has no target keypoints around it but
/// lower ones, and its virtual correspondence (a weighted mean of them) comes out low: with pairs 10 frames apart the
/// fine layers' estimates pitch by about +0.14 deg from it (docs/experiments.md "Where the fine layers' rotation
/// error is made").
torch::Tensor top_of_view(const torch::Tensor& xyz, double quantile = 0.99, double min_range_m = 5.0);

}  // namespace hdmnet::model
