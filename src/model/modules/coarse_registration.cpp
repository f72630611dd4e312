#include "hdmnet/model/modules/coarse_registration.h"

#include "hdmnet/model/ops/gather.h"
#include "hdmnet/model/ops/kabsch.h"
#include "hdmnet/model/ops/knn.h"

namespace hdmnet::model {

namespace {
constexpr double kEps = 1e-6;

torch::Tensor unit(const torch::Tensor& d) {
  return torch::nn::functional::normalize(d, torch::nn::functional::NormalizeFuncOptions().dim(-1).eps(1e-8));
}

// Neighbourhood consensus (HRegNet mode; our decision, HRegNet's exact form is not published): rigid motion keeps
// distances, so for source i, candidate j and each of i's spatial neighbours m, compare |x_i - x_m| with
// |y_j - y*(m)|, y*(m) = m's first (best-descriptor) candidate; feature = mean_m exp(-| difference | / 1 m).
torch::Tensor neighborhood_consensus(const torch::Tensor& src_xyz, const torch::Tensor& cand_xyz, int64_t kn) {
  const auto nn_idx = ops::knn_brute_force(src_xyz, src_xyz, kn + 1).second.slice(2, 1);  // drop self: [B, N, kn]
  const auto nn_xyz = ops::gather_points(src_xyz, nn_idx);                                // [B, N, kn, 3]
  const auto d_src = (nn_xyz - src_xyz.unsqueeze(2)).norm(2, -1);                         // [B, N, kn]
  const auto best = cand_xyz.select(2, 0);                                                // [B, N, 3]
  const auto nn_best = ops::gather_points(best, nn_idx);                                  // [B, N, kn, 3]
  const auto d_tgt = (cand_xyz.unsqueeze(3) - nn_best.unsqueeze(2)).norm(2, -1);          // [B, N, k, kn]
  return torch::exp(-(d_tgt - d_src.unsqueeze(2)).abs()).mean(-1, true);                  // [B, N, k, 1]
}
}  // namespace

torch::Tensor feature_consistency_similarity(const torch::Tensor& src_desc, const torch::Tensor& cand_desc) {
  const auto s = (unit(src_desc).unsqueeze(2) * unit(cand_desc)).sum(-1, true);  // [B, N, k, 1]
  return s / (s.amax(2, true) + kEps);
}

torch::Tensor bilateral_consensus(const torch::Tensor& src_desc, const torch::Tensor& cand_desc,
                                  const torch::Tensor& idx) {
  const auto C = torch::bmm(unit(src_desc), unit(cand_desc).transpose(1, 2));  // [B, N, Nc]
  const auto row_max = C.amax(2, true);                                        // best over all candidates
  const auto col_max = C.amax(1);                                              // [B, Nc] best over all sources
  const auto c_ij = torch::gather(C, 2, idx);                                  // [B, N, k]
  const auto src_side = c_ij / (row_max + kEps);
  const auto tgt_side = c_ij / (torch::gather(col_max.unsqueeze(1).expand({-1, idx.size(1), -1}), 2, idx) + kEps);
  return torch::stack({src_side, tgt_side}, -1);
}

CoarseRegistrationImpl::CoarseRegistrationImpl(const HDMNetOptions& o) : options_(o) {
  const int C = o.layers[2].descriptor_dim();
  const int base = 12 + 2 * C;  // F_G (10) + F_D (2C + 2)
  const bool fs = o.feature_similarity && !o.hregnet_mode;
  const bool dm = o.double_matching && !o.hregnet_mode;
  if (dm) first_ = register_module("first", SoftMatching(base + (fs ? 1 : 0), o.coarse_width, false, 0));
  const int extra = o.hregnet_mode ? 3 : (fs ? 1 : 0) + 2;  // [f_s], bilateral (2) [, neighbourhood]
  second_ = register_module("second", SoftMatching(base + extra, o.coarse_width, true, 0));
}

RegistrationStep CoarseRegistrationImpl::forward(const PointSet& source, const PointSet& target) {
  const bool fs = options_.feature_similarity && !options_.hregnet_mode;
  const bool dm = options_.double_matching && !options_.hregnet_mode;
  PointSet candidates = target;

  if (dm) {
    // Stage 1: descriptor-space clusters of k1 target keypoints; one updated target point per source point.
    const auto idx = ops::knn_brute_force(source.desc, target.desc, options_.coarse_k1).second;
    torch::Tensor extra;
    if (fs) extra = feature_consistency_similarity(source.desc, ops::gather_points(target.desc, idx));
    auto [feats, cand_xyz] = candidate_features(source, target, idx, extra);
    const auto m = first_->forward(feats, cand_xyz, torch::Tensor());
    const auto a = m.attention.unsqueeze(-1);  // [B, N, k, 1]
    PointSet updated{m.correspondence, (a * ops::gather_points(target.desc, idx)).sum(2),
                     (a * ops::gather_points(target.sigma.unsqueeze(-1), idx)).sum(2).squeeze(-1)};
    // Sparse-to-denser: the N updated points together with the N original target points.
    candidates = options_.sparse_to_denser
                     ? PointSet{torch::cat({updated.xyz, target.xyz}, 1), torch::cat({updated.desc, target.desc}, 1),
                                torch::cat({updated.sigma, target.sigma}, 1)}
                     : updated;
  }

  // Stage 2 (or the single matching): kNN over the whole candidate set in descriptor space.
  const auto idx = ops::knn_brute_force(source.desc, candidates.desc, options_.coarse_k2).second;
  const auto cand_desc = ops::gather_points(candidates.desc, idx);
  std::vector<torch::Tensor> extra;
  if (fs) extra.push_back(feature_consistency_similarity(source.desc, cand_desc));
  extra.push_back(bilateral_consensus(source.desc, candidates.desc, idx));
  if (options_.hregnet_mode)
    extra.push_back(
        neighborhood_consensus(source.xyz, ops::gather_points(candidates.xyz, idx), options_.neighborhood_k));
  auto [feats, cand_xyz] = candidate_features(source, candidates, idx, torch::cat(extra, -1));
  const auto m = second_->forward(feats, cand_xyz, torch::Tensor());

  RegistrationStep step;
  std::tie(step.R, step.t) = ops::weighted_kabsch(source.xyz, m.correspondence, m.confidence);
  step.source = source.xyz;
  step.correspondence = m.correspondence;
  step.confidence = m.confidence;
  return step;
}

}  // namespace hdmnet::model
