#include "hdmnet/model/modules/fine_registration.h"

#include "hdmnet/model/ops/interpolate.h"
#include "hdmnet/model/ops/kabsch.h"
#include "hdmnet/model/ops/knn.h"

namespace hdmnet::model {

FineRegistrationImpl::FineRegistrationImpl(const HDMNetOptions& o, int layer) : options_(o) {
  const int C = o.layers[static_cast<std::size_t>(layer)].descriptor_dim();
  matching_ = register_module("matching", SoftMatching(2 * C + 12, 2 * C, true, o.mask ? o.mask_hidden : 0));
}

RegistrationStep FineRegistrationImpl::forward(const PointSet& source, const PointSet& target,
                                               const RegistrationStep& previous) {
  // Step 1: move the source keypoints by the coarser estimate.
  auto apply = [&](const torch::Tensor& x) {
    return torch::matmul(x, previous.R.transpose(1, 2)) + previous.t.unsqueeze(1);
  };
  PointSet moved{apply(source.xyz), source.desc, source.sigma};

  // Step 2: the mask, from the coarser layer's confidences upsampled by inverse-distance interpolation (eq. 4).
  torch::Tensor mask_input;
  if (options_.mask)
    mask_input =
        ops::idw_interpolate(source.xyz, previous.source, previous.confidence.unsqueeze(-1), options_.interpolation_k)
            .transpose(1, 2);  // [B, 1, N]

  // Steps 3-4: Euclidean candidates, features, masked attention, confidence, Kabsch for the increment.
  const auto idx = ops::knn(moved.xyz, target.xyz, options_.fine_k).second;
  auto [feats, cand_xyz] = candidate_features(moved, target, idx, torch::Tensor());
  const auto m = matching_->forward(feats, cand_xyz, mask_input);
  auto [dR, dt] = ops::weighted_kabsch(moved.xyz, m.correspondence, m.confidence);

  RegistrationStep step;
  step.R = torch::matmul(dR, previous.R);  // T_l = dT_l * T_{l+1}
  step.t = torch::matmul(dR, previous.t.unsqueeze(-1)).squeeze(-1) + dt;
  step.source = source.xyz;
  step.correspondence = m.correspondence;
  step.confidence = m.confidence;
  return step;
}

}  // namespace hdmnet::model
