#include "hdmnet/model/hdmnet.h"

#include "hdmnet/core/error.h"

namespace hdmnet::model {

PointSet point_set(const PyramidLevel& level) {
  return {level.keypoints, level.descriptors.transpose(1, 2), level.sigma};
}

HDMNetImpl::HDMNetImpl(const HDMNetOptions& options) : options_(options) {
  options_.validate();
  pyramid_ = register_module("pyramid", FeaturePyramid(options_));
  coarse_ = register_module("coarse", CoarseRegistration(options_));
  fine2_ = register_module("fine2", FineRegistration(options_, 1));
  fine1_ = register_module("fine1", FineRegistration(options_, 0));
}

std::pair<PyramidOutput, PyramidOutput> HDMNetImpl::features(const torch::Tensor& source, const torch::Tensor& target) {
  TORCH_CHECK(source.dim() == 3 && source.size(2) == 3 && target.sizes() == source.sizes(),
              "HDMNet: source and target should both be [B, N, 3], got ", source.sizes(), " and ", target.sizes());
  // Siamese: one pass over the stacked clouds (shared weights; larger batched products).
  const int64_t B = source.size(0);
  const PyramidOutput both = pyramid_->forward(torch::cat({source, target}, 0));
  PyramidOutput s, t;
  for (std::size_t l = 0; l < 3; ++l) {
    auto split = [&](const torch::Tensor& x, PyramidLevel& a, PyramidLevel& b, torch::Tensor PyramidLevel::*f) {
      a.*f = x.slice(0, 0, B);
      b.*f = x.slice(0, B);
    };
    split(both[l].keypoints, s[l], t[l], &PyramidLevel::keypoints);
    split(both[l].sigma, s[l], t[l], &PyramidLevel::sigma);
    split(both[l].descriptors, s[l], t[l], &PyramidLevel::descriptors);
    split(both[l].features, s[l], t[l], &PyramidLevel::features);
  }
  return {s, t};
}

PyramidOutput HDMNetImpl::pyramid_features(const torch::Tensor& xyz) {
  TORCH_CHECK(xyz.dim() == 3 && xyz.size(2) == 3, "HDMNet: clouds should be [B, N, 3], got ", xyz.sizes());
  return pyramid_->forward(xyz);
}

HDMNetOutput HDMNetImpl::forward(const torch::Tensor& source, const torch::Tensor& target,
                                 const std::function<void(const char*)>& finished, int fine_passes) {
  auto [s, t] = features(source, target);
  if (finished) finished("pyramid");
  FineControls fine;
  fine.passes = fine_passes;
  return register_pyramids(std::move(s), std::move(t), finished, fine);
}

HDMNetOutput HDMNetImpl::register_pyramids(PyramidOutput source, PyramidOutput target,
                                           const std::function<void(const char*)>& finished, const FineControls& fine) {
  TORCH_CHECK(fine.passes >= 1, "HDMNet: fine_passes must be at least 1, got ", fine.passes);
  const FineStart* fine_start = fine.start;
  auto done = [&](const char* part) {
    if (finished) finished(part);
  };
  TORCH_CHECK(source[0].keypoints.size(0) == target[0].keypoints.size(0),
              "HDMNet: source and target pyramids of different batch sizes");
  HDMNetOutput out;
  out.source = std::move(source);
  out.target = std::move(target);
  out.steps[2] = coarse_->forward(point_set(out.source[2]), point_set(out.target[2]));
  done("coarse");
  RegistrationStep first = out.steps[2];
  if (fine_start) {
    TORCH_CHECK(fine_start->R.sizes() == first.R.sizes() && fine_start->t.sizes() == first.t.sizes(),
                "HDMNet: the fine layers' start should be R ", first.R.sizes(), " and t ", first.t.sizes(), ", got ",
                fine_start->R.sizes(), " and ", fine_start->t.sizes());
    first.R = fine_start->R.to(first.R.options());
    first.t = fine_start->t.to(first.t.options());
  }
  if (fine.view_limit.defined())
    TORCH_CHECK(fine.view_limit.dim() == 1 && fine.view_limit.size(0) == first.R.size(0),
                "HDMNet: the view limit should be [", first.R.size(0), "], got ", fine.view_limit.sizes());
  out.steps[1] = fine2_->forward(point_set(out.source[1]), point_set(out.target[1]), first, fine.view_limit);
  done("fine2");
  out.steps[0] = fine1_->forward(point_set(out.source[0]), point_set(out.target[0]), out.steps[1], fine.view_limit);
  done("fine1");
  for (int pass = 1; pass < fine.passes; ++pass) {
    // Layer 2 as trained sees the coarse layer's keypoints and confidences; only the estimate it starts from moves.
    RegistrationStep start = out.steps[2];
    start.R = out.steps[0].R;
    start.t = out.steps[0].t;
    out.steps[1] = fine2_->forward(point_set(out.source[1]), point_set(out.target[1]), start, fine.view_limit);
    out.steps[0] = fine1_->forward(point_set(out.source[0]), point_set(out.target[0]), out.steps[1], fine.view_limit);
  }
  return out;
}

HDMNet with_sampling(HDMNet& net, const HDMNetOptions& options) {
  // The same copy as with_architecture, where every weight is kept.
  std::vector<std::string> fresh;
  HDMNet out = with_architecture(net, options, &fresh);
  if (!fresh.empty())
    throw Error("with_sampling: the options change the weight " + fresh.front() + ", not only sampling sizes");
  return out;
}

HDMNet with_architecture(HDMNet& net, const HDMNetOptions& options, std::vector<std::string>* fresh) {
  HDMNet out(options);
  torch::NoGradGuard no_grad;
  auto copy = [&](const auto& from, const auto& to) {
    for (const auto& item : to) {
      const torch::Tensor* source = from.find(item.key());
      if (source && source->sizes() == item.value().sizes())
        item.value().copy_(*source);
      else if (fresh)
        fresh->push_back(item.key());
    }
  };
  copy(net->named_parameters(), out->named_parameters());
  copy(net->named_buffers(), out->named_buffers());
  out->to(net->parameters().front().device());
  out->train(net->is_training());
  return out;
}

}  // namespace hdmnet::model
