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
  RegistrationStep forward(const PointSet& source, const PointSet& target, const RegistrationStep& previous);

 private:
  HDMNetOptions options_;
  SoftMatching matching_{nullptr};
};
TORCH_MODULE(FineRegistration);

}  // namespace hdmnet::model
