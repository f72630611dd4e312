// Coarse registration at layer 3 (docs/design/model.md "Coarse registration"): feature-consistency double-soft matching
// with sparse-to-denser candidates and bilateral consensus, then weighted Kabsch. The ablation switches
// (docs/design/model.md "Ablation switches") and HRegNet's single matching with bilateral + neighbourhood consensus are
// options.
#pragma once

#include <torch/torch.h>

#include "hdmnet/model/modules/soft_matching.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

struct RegistrationStep {
  torch::Tensor R;               ///< [B, 3, 3] cumulative rotation after this layer
  torch::Tensor t;               ///< [B, 3]
  torch::Tensor source;          ///< [B, N, 3] source keypoints of this layer (untransformed)
  torch::Tensor correspondence;  ///< [B, N, 3] virtual correspondences in the target frame
  torch::Tensor confidence;      ///< [B, N]
  /// [B, N] the weights of the layer's Kabsch step: the confidences, less those of the source keypoints the view
  /// limit leaves out (FineRegistrationImpl::forward). Undefined: the confidences themselves.
  torch::Tensor weight;
  const torch::Tensor& kabsch_weight() const { return weight.defined() ? weight : confidence; }
};

/// Feature-consistency similarity (eq. 2-3): cos(d_i, d_j) / max over the cluster of cos(d_i, d_m), eps 1e-6.
/// src_desc [B, N, C], cand_desc [B, N, k, C] -> [B, N, k, 1].
torch::Tensor feature_consistency_similarity(const torch::Tensor& src_desc, const torch::Tensor& cand_desc);

/// Bilateral consensus (HRegNet): for source i and candidate j = idx[i, :], cos(d_i, d_j) / max_n cos(d_i, d_n)
/// over all candidates n and cos(d_j, d_i) / max_m cos(d_j, d_m) over all sources m -> [B, N, k, 2].
torch::Tensor bilateral_consensus(const torch::Tensor& src_desc, const torch::Tensor& cand_desc,
                                  const torch::Tensor& idx);

class CoarseRegistrationImpl : public torch::nn::Module {
 public:
  explicit CoarseRegistrationImpl(const HDMNetOptions& options);
  RegistrationStep forward(const PointSet& source, const PointSet& target);

 private:
  HDMNetOptions options_;
  SoftMatching first_{nullptr};   ///< stage 1 (double matching only)
  SoftMatching second_{nullptr};  ///< stage 2, or the single matching
};
TORCH_MODULE(CoarseRegistration);

}  // namespace hdmnet::model
