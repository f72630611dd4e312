// Every size and switch of the network (docs/design/model.md "Presets") in one typed struct, with the paper's preset.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace hdmnet::model {

/// One layer of the siamese feature pyramid (docs/design/model.md "Feature pyramid").
struct PyramidLayerOptions {
  int num_keypoints = 0;            ///< M: candidates sampled (FPS at layer 1, WFPS above)
  int k = 0;                        ///< neighbours grouped per candidate
  std::vector<int> grouping_mlp;    ///< widths after the C_in + 4 input, e.g. {32, 32, 64}; last = C
  std::vector<int> descriptor_mlp;  ///< widths after the 3C concatenation, e.g. {32, 64}; last = descriptor dim
  int feature_dim() const { return grouping_mlp.back(); }
  int descriptor_dim() const { return descriptor_mlp.back(); }
};

struct HDMNetOptions {
  int num_points = 16384;  ///< points per cloud after voxelisation and sampling (docs/design/model.md "Data flow")
  double voxel_size_m = 0.3;
  std::array<PyramidLayerOptions, 3> layers;

  // Coarse registration at layer 3 (docs/design/model.md "Coarse registration").
  int coarse_k1 = 8;       ///< first soft matching: candidates per source keypoint (descriptor space)
  int coarse_k2 = 8;       ///< second soft matching over the sparse-to-denser candidate set
  int coarse_width = 512;  ///< matching MLP width (3 layers) and confidence-head width
  // Fine registration at layers 2 and 1 (docs/design/model.md "Fine registration").
  int fine_k = 8;           ///< Euclidean candidates per source keypoint
  int mask_hidden = 32;     ///< mask MLP: Conv1d 1 -> mask_hidden -> C_mlp
  int interpolation_k = 3;  ///< inverse-distance interpolation of confidences (eq. 4)

  // Ablation switches (docs/design/model.md "Ablation switches", paper Table 2).
  bool double_matching = true;     ///< DM: two soft matchings; off = one soft matching
  bool sparse_to_denser = true;    ///< STD: stage 2 over updated + original targets; off = updated only
  bool feature_similarity = true;  ///< f_s: feature-consistency similarity (eq. 2-3)
  bool mask = true;                ///< hierarchical mask in the fine layers
  bool hregnet_mode = false;       ///< HRegNet's coarse layer: single matching, bilateral + neighbourhood consensus
  int neighborhood_k = 8;          ///< spatial neighbours used by the neighbourhood consensus (HRegNet mode)

  /// The paper's numbers: 16384 points, 1024/512/256 keypoints, k 64/32/16, widths of docs/design/model.md "Presets".
  static HDMNetOptions paper();
  /// A reduced configuration (same architecture, fewer points and keypoints, narrower MLPs) for tests and for
  /// training on a 2-core CPU.
  static HDMNetOptions small();
  /// "paper" or "small"; throws hdmnet::Error otherwise.
  static HDMNetOptions preset(const std::string& name);

  /// Throws hdmnet::Error naming the first inconsistent value (e.g. keypoints exceeding the layer's input).
  void validate() const;

  nlohmann::json to_json() const;
  static HDMNetOptions from_json(const nlohmann::json& j);
  /// The ablation switches that are not HDMNet's, in Table 2's names ("w/o DM, w/o mask"), or "HRegNet coarse
  /// layer" (which has no DM, STD or f_s to switch); empty for HDMNet itself.
  std::string variant() const;
  /// Human-readable differences ("layers[0].k: 64 vs 32"); empty when equal.
  std::vector<std::string> differences(const HDMNetOptions& other) const;
};

}  // namespace hdmnet::model
