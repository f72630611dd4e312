#include "hdmnet/model/modules/fine_registration.h"

#include <cmath>

#include "hdmnet/model/ops/interpolate.h"
#include "hdmnet/model/ops/kabsch.h"
#include "hdmnet/model/ops/knn.h"

namespace hdmnet::model {

FineRegistrationImpl::FineRegistrationImpl(const HDMNetOptions& o, int layer) : options_(o) {
  const int C = o.layers[static_cast<std::size_t>(layer)].descriptor_dim();
  matching_ = register_module("matching", SoftMatching(2 * C + 12, 2 * C, true, o.mask ? o.mask_hidden : 0));
}

RegistrationStep FineRegistrationImpl::forward(const PointSet& source, const PointSet& target,
                                               const RegistrationStep& previous, const torch::Tensor& view_limit) {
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
  torch::Tensor weight = m.confidence;
  if (view_limit.defined()) {
    // Test-time, untrained: the source keypoints the target would see above its view are left out of the Kabsch
    // step (their correspondences are pulled down, top_of_view), where that keeps most of the layer's confidence.
    const auto& p = moved.xyz;
    const auto elevation = torch::atan2(p.select(2, 2), torch::hypot(p.select(2, 0), p.select(2, 1)));  // [B, N]
    const auto limit = view_limit.to(elevation.options()).unsqueeze(1);
    const auto kept = m.confidence * (elevation <= limit).to(m.confidence.scalar_type());
    const auto enough = (kept.sum(1, true) > 0.5 * m.confidence.sum(1, true)) & limit.isfinite();
    weight = torch::where(enough, kept, m.confidence);
  }
  auto [dR, dt] = ops::weighted_kabsch(moved.xyz, m.correspondence, weight);

  RegistrationStep step;
  step.R = torch::matmul(dR, previous.R);  // T_l = dT_l * T_{l+1}
  step.t = torch::matmul(dR, previous.t.unsqueeze(-1)).squeeze(-1) + dt;
  step.source = source.xyz;
  step.correspondence = m.correspondence;
  step.confidence = m.confidence;
  if (view_limit.defined()) step.weight = weight;
  return step;
}

torch::Tensor top_of_view(const torch::Tensor& xyz, double quantile, double min_range_m) {
  TORCH_CHECK(xyz.dim() == 3 && xyz.size(2) == 3, "top_of_view: xyz should be [B, N, 3], got ", xyz.sizes());
  TORCH_CHECK(quantile >= 0 && quantile <= 1, "top_of_view: quantile should be in [0, 1], got ", quantile);
  const auto range = torch::hypot(xyz.select(2, 0), xyz.select(2, 1));
  const auto elevation = torch::atan2(xyz.select(2, 2), range);
  const auto far = torch::where(range > min_range_m, elevation, torch::full_like(elevation, NAN));
  return torch::nanquantile(far, quantile, 1);
}

}  // namespace hdmnet::model
