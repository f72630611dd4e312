// Training losses of docs/design/model.md "Losses".
#pragma once

#include <torch/types.h>

#include <array>

#include "hdmnet/model/hdmnet.h"

namespace hdmnet::model {

/// Registration loss of one layer (eq. 5-6): mean over the batch of |t_hat - t|_2 + alpha |R_hat^T R - I|_F.
torch::Tensor registration_loss(const torch::Tensor& R_pred, const torch::Tensor& t_pred, const torch::Tensor& R_gt,
                                const torch::Tensor& t_gt, double alpha);
/// Averaged over the three layers of a forward pass.
torch::Tensor registration_loss(const HDMNetOutput& out, const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                                double alpha);

/// Each keypoint's nearest counterpart under the ground truth (source keypoints moved by R_gt, t_gt), found without
/// gradients from the exact [B, M, N] distances: the pairs the chamfer loss differentiates, and the positives of the
/// contrastive loss. Found once per layer and passed to both when both run (a training step of stage full).
struct GroundTruthNeighbours {
  torch::Tensor j_src, d_src;  ///< [B, M]: each source keypoint's nearest target keypoint (index), and how far
  torch::Tensor j_tgt, d_tgt;  ///< [B, N]: each target keypoint's nearest moved source keypoint, and how far
};
GroundTruthNeighbours ground_truth_neighbours(const torch::Tensor& src_xyz, const torch::Tensor& tgt_xyz,
                                              const torch::Tensor& R_gt, const torch::Tensor& t_gt);
using PyramidNeighbours = std::array<GroundTruthNeighbours, 3>;
PyramidNeighbours ground_truth_neighbours(const PyramidOutput& source, const PyramidOutput& target,
                                          const torch::Tensor& R_gt, const torch::Tensor& t_gt);

/// Probabilistic chamfer loss of one layer (detector): source keypoints moved by the ground truth; d_ij =
/// |x'_i - y_j| (not squared); for each i its nearest j*, sigma_bar = (sigma_i + sigma_j*) / 2; term =
/// mean_i[log sigma_bar + d_ij* / sigma_bar]; plus the symmetric term from target to source. `neighbours`: the
/// nearest pairs when already found (else found here).
torch::Tensor probabilistic_chamfer_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_sigma,
                                         const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_sigma,
                                         const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                                         const GroundTruthNeighbours* neighbours = nullptr);

struct MatchingLossOptions {
  double temperature = 0.1;  ///< T in S_ij = 1 / ((|d_i - d_j| + 1e-3) T)
  double sigma_max = 3.0;    ///< w = clamp(sigma_max - sigma, min 0.01)
};
/// Matching loss of one layer (descriptor): softmax over j of S_ij gives y_hat_i = sum_j p_ij y_j, softmax over i
/// gives x_hat_j; L = mean(w^S |x' - y_hat|) + mean(w^T |y - x_hat|), w normalised by its mean and detached.
/// desc [B, C, M].
torch::Tensor matching_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_desc, const torch::Tensor& src_sigma,
                            const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc, const torch::Tensor& tgt_sigma,
                            const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                            const MatchingLossOptions& options = {});

/// A contrastive alternative to the matching loss (not in the paper; `hdmnet train --descriptor-loss nce`): for each
/// source keypoint whose ground-truth position has a target keypoint within `radius_m`, cross-entropy of picking that
/// nearest target keypoint among all target keypoints with logits -|d_i - d_j| / temperature; symmetric (target to
/// source too), averaged over the keypoints that have a counterpart (0 when none has). The matching loss pulls a
/// soft-argmax position towards the truth, a weak signal while descriptors are uninformative; this one scores the
/// right candidate directly, as the descriptor losses of FCGF / D3Feat do.
torch::Tensor contrastive_descriptor_loss(const torch::Tensor& src_xyz, const torch::Tensor& src_desc,
                                          const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc,
                                          const torch::Tensor& R_gt, const torch::Tensor& t_gt, double radius_m = 1.0,
                                          double temperature = 1.0, const GroundTruthNeighbours* neighbours = nullptr);

/// Sums over the three pyramid layers.
torch::Tensor probabilistic_chamfer_loss(const PyramidOutput& source, const PyramidOutput& target,
                                         const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                                         const PyramidNeighbours* neighbours = nullptr);
torch::Tensor matching_loss(const PyramidOutput& source, const PyramidOutput& target, const torch::Tensor& R_gt,
                            const torch::Tensor& t_gt, const MatchingLossOptions& options = {});
torch::Tensor contrastive_descriptor_loss(const PyramidOutput& source, const PyramidOutput& target,
                                          const torch::Tensor& R_gt, const torch::Tensor& t_gt, double radius_m = 1.0,
                                          double temperature = 1.0, const PyramidNeighbours* neighbours = nullptr);

/// Our addition (off by default; the paper trains the coarse layer through the transform alone): losses on each
/// correspondence of a registration step. e_i = |c_i - (R_gt s_i + t_gt)|, the distance of source keypoint i's virtual
/// correspondence from where the ground truth puts it. `position` = mean_i min(e_i, cap_m) (a keypoint whose true
/// position is further off than cap_m, e.g. one without a counterpart, pulls nothing): attention that picks the right
/// candidate. `confidence` = the binary cross-entropy of the confidences against e_i < inlier_m (e_i held fixed):
/// confidences that rank inliers first.
struct CorrespondenceLoss {
  torch::Tensor position, confidence;
};
CorrespondenceLoss correspondence_loss(const RegistrationStep& step, const torch::Tensor& R_gt,
                                       const torch::Tensor& t_gt, double inlier_m = 1.0, double cap_m = 2.0);

/// Diagnostic (not a loss): the share of source keypoints whose nearest target keypoint in descriptor space lies
/// within `radius_m` of the ground-truth position, among the source keypoints that have some target keypoint that
/// close (a virtual keypoint need not have a counterpart). The quantity the coarse matching relies on; NaN when no
/// source keypoint has a counterpart. desc [B, C, M].
double descriptor_inlier_ratio(const torch::Tensor& src_xyz, const torch::Tensor& src_desc,
                               const torch::Tensor& tgt_xyz, const torch::Tensor& tgt_desc, const torch::Tensor& R_gt,
                               const torch::Tensor& t_gt, double radius_m = 1.0);

/// Diagnostic: keypoint repeatability, the share of source keypoints that, moved by the ground truth, have a
/// target keypoint within `radius_m` (what any matching of keypoints is bounded by). xyz [B, M, 3].
double keypoint_repeatability(const torch::Tensor& src_xyz, const torch::Tensor& tgt_xyz, const torch::Tensor& R_gt,
                              const torch::Tensor& t_gt, double radius_m = 1.0);

/// Diagnostic: among the `k` most confident correspondences of each pair of a registration step, the share whose
/// virtual correspondence lies within `radius_m` of where the ground truth puts its source keypoint (the paper's
/// Fig. 5 draws such correspondences).
double confident_inlier_ratio(const RegistrationStep& step, const torch::Tensor& R_gt, const torch::Tensor& t_gt,
                              int64_t k = 5, double radius_m = 1.0);

}  // namespace hdmnet::model
