// The whole network (docs/design/model.md "Data flow"): siamese feature pyramid, coarse registration at layer 3, fine
// registration at layers 2 and 1. Returns every layer's cumulative transform and confidences.
#pragma once

#include <torch/torch.h>

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "hdmnet/model/modules/coarse_registration.h"
#include "hdmnet/model/modules/feature_pyramid.h"
#include "hdmnet/model/modules/fine_registration.h"
#include "hdmnet/model/options.h"

namespace hdmnet::model {

struct HDMNetOutput {
  PyramidOutput source;  ///< feature pyramid of the source cloud
  PyramidOutput target;
  /// steps[0] = layer 1 (final estimate), steps[1] = layer 2, steps[2] = layer 3 (coarse).
  std::array<RegistrationStep, 3> steps;
  const torch::Tensor& R() const { return steps[0].R; }
  const torch::Tensor& t() const { return steps[0].t; }
};

/// Where the fine layers start instead of the coarse estimate: R [B, 3, 3], t [B, 3], in the network's axes. A
/// diagnostic (`hdmnet visualize --fine-from-gt`): started at the ground truth, the fine layers show where they
/// settle by themselves, apart from the error of the coarse layer they otherwise start from.
struct FineStart {
  torch::Tensor R;
  torch::Tensor t;
};

/// How the fine layers run at test time; the defaults run them as trained.
struct FineControls {
  /// > 1 runs the fine layers again from their own result (test-time iteration, untrained: each pass starts layer 2
  /// from the previous layer-1 estimate, with the coarse layer's confidences as its mask).
  int passes = 1;
  /// When given, replaces the coarse estimate where layer 2 starts (the coarse layer still runs: its confidences
  /// make layer 2's mask, and steps[2] keeps its estimate).
  const FineStart* start = nullptr;
  /// [B] radians, when defined: each fine layer's Kabsch step leaves out the source keypoints the target would see
  /// above it (FineRegistrationImpl::forward; top_of_view of the target less a margin).
  torch::Tensor view_limit;
};

class HDMNetImpl : public torch::nn::Module {
 public:
  explicit HDMNetImpl(const HDMNetOptions& options);
  /// source, target [B, N, 3] float on the module's device -> every layer's T_target_source.
  /// `finished`, when given, is called after each part ("pyramid", "coarse", "fine2", "fine1"): a profiler's hook.
  /// `fine_passes`: FineControls::passes.
  HDMNetOutput forward(const torch::Tensor& source, const torch::Tensor& target,
                       const std::function<void(const char* part)>& finished = nullptr, int fine_passes = 1);
  /// Only the feature pyramid of both clouds (training stages 1a and 1b).
  std::pair<PyramidOutput, PyramidOutput> features(const torch::Tensor& source, const torch::Tensor& target);
  /// The feature pyramid of clouds [B, N, 3], one by one (the network has no randomness: a cloud's pyramid does not
  /// depend on the others in the batch, nor on the cloud it is matched with).
  PyramidOutput pyramid_features(const torch::Tensor& xyz);
  /// Registration from pyramids already computed (same batch size): forward() after features(). Lets one target's
  /// pyramid serve several source hypotheses (the robust mode).
  HDMNetOutput register_pyramids(PyramidOutput source, PyramidOutput target,
                                 const std::function<void(const char* part)>& finished = nullptr,
                                 const FineControls& fine = {});

  const HDMNetOptions& options() const { return options_; }
  FeaturePyramid& pyramid() { return pyramid_; }

 private:
  HDMNetOptions options_;
  FeaturePyramid pyramid_{nullptr};
  CoarseRegistration coarse_{nullptr};
  FineRegistration fine2_{nullptr};
  FineRegistration fine1_{nullptr};
};
TORCH_MODULE(HDMNet);

/// The same weights in a network of other sampling sizes (points, keypoints, neighbour counts), which the weights do
/// not depend on; e.g. a model trained at 4096 points continued at 16384. Throws hdmnet::Error naming the first
/// weight whose shape differs (the options change a width or a switch).
HDMNet with_sampling(HDMNet& net, const HDMNetOptions& options);

/// A network of other architecture switches (the ablations of Table 2, the HRegNet mode) that keeps every weight of
/// `net` whose name and shape it shares; the others keep their fresh initialisation, and their names are appended to
/// `fresh` when given. The pyramid is shared by every variant, so a stage-1 checkpoint starts each one's stage 2.
HDMNet with_architecture(HDMNet& net, const HDMNetOptions& options, std::vector<std::string>* fresh = nullptr);

/// channels-last view of a pyramid level, as the matching consumes it.
PointSet point_set(const PyramidLevel& level);

}  // namespace hdmnet::model
