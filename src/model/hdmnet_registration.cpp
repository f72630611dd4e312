#include "hdmnet/model/hdmnet_registration.h"

#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "hdmnet/core/error.h"

namespace hdmnet::model {

namespace fs = std::filesystem;

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

torch::Tensor to_tensor(const PointCloud& cloud, const torch::Device& device) {
  // xyz is N packed Vector3f: wrap without a copy, then copy once to the device.
  auto t = torch::from_blob(const_cast<Eigen::Vector3f*>(cloud.xyz.data()), {1, static_cast<int64_t>(cloud.size()), 3},
                            torch::kFloat);
  return t.to(device, /*non_blocking=*/false, /*copy=*/true);
}

// [M, 3] tensor on any device -> M points (one copy to the CPU).
std::vector<Eigen::Vector3f> to_points(const torch::Tensor& xyz) {
  const auto c = xyz.to(torch::kCPU, torch::kFloat).contiguous();
  const float* p = c.data_ptr<float>();
  std::vector<Eigen::Vector3f> out(static_cast<std::size_t>(c.size(0)));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = Eigen::Vector3f(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return out;
}
}  // namespace

std::string default_model_path() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("HDMNET_MODEL")) candidates.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / ".." / "models" / "hdmnet_kitti.pt");  // build/bin -> checkout
    candidates.push_back(exe.parent_path() / ".." / "share" / "hdmnet" / "models" / "hdmnet_kitti.pt");
  }
  candidates.push_back(fs::path(HDMNET_SOURCE_DIR) / "models" / "hdmnet_kitti.pt");
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return fs::weakly_canonical(c, ec).string();
  return {};
}

HDMNetRegistration::HDMNetRegistration(const HDMNetRegistrationOptions& options)
    : options_(options), device_(options.device) {
  const std::string path = options.model_path.empty() ? default_model_path() : options.model_path;
  if (!path.empty()) {
    net_ = load_checkpoint(path, device_, &info_);
    source_ = path;
  } else {
    torch::manual_seed(options.seed);
    info_.options = HDMNetOptions::paper();
    info_.metadata = {{"trained", false}};
    net_ = HDMNet(info_.options);
    net_->to(device_);
    source_ = "";
  }
  net_->eval();
}

std::string HDMNetRegistration::describe() const {
  if (!trained())
    return std::string("RANDOM WEIGHTS (") + (source_.empty() ? "no trained model found" : source_) +
           "): estimates are meaningless until a trained model is given with --model";
  return "trained model " + source_;
}

PreprocessOptions HDMNetRegistration::preprocessing() const {
  PreprocessOptions p;
  p.voxel_size_m = info_.options.voxel_size_m;
  p.num_points = static_cast<std::size_t>(info_.options.num_points);
  p.seed = options_.seed;
  return p;
}

RegistrationResult HDMNetRegistration::register_pair(const PointCloud& source, const PointCloud& target) {
  return run(source, target, nullptr);
}

RegistrationResult HDMNetRegistration::run(const PointCloud& source, const PointCloud& target,
                                           RegistrationDetails* details) {
  const auto n = static_cast<std::size_t>(info_.options.num_points);
  if (source.size() != n || target.size() != n)
    throw Error("hdmnet: the network takes " + std::to_string(n) + " points per cloud, got " +
                std::to_string(source.size()) + " and " + std::to_string(target.size()) +
                " (preprocess with preprocessing() first)");
  const auto t0 = std::chrono::steady_clock::now();
  torch::InferenceMode guard;
  const auto src = to_tensor(source, device_), tgt = to_tensor(target, device_);
  const HDMNetOutput out = net_->forward(src, tgt);
  auto layer_transform = [&](const RegistrationStep& step) {
    const auto R = step.R[0].to(torch::kCPU, torch::kDouble).contiguous();
    const auto t = step.t[0].to(torch::kCPU, torch::kDouble).contiguous();
    Transform T = Transform::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) T.linear()(i, j) = R[i][j].item<double>();
      T.translation()(i) = t[i].item<double>();
    }
    return T;
  };
  RegistrationResult r;
  r.T_target_source = layer_transform(out.steps[0]);
  r.confidence = out.steps[0].confidence.mean().item<double>();
  r.valid = r.T_target_source.matrix().allFinite();
  r.inliers = static_cast<std::size_t>((out.steps[0].confidence > 0.5).sum().item<int64_t>());
  r.message = trained() ? "" : "random weights";
  r.method_time_ms = ms_since(t0);
  if (details) {
    // The network works in the clouds' own coordinates (preprocessing neither centres nor scales), so its
    // keypoints and correspondences need no mapping back.
    for (std::size_t l = 0; l < 3; ++l) {
      details->layer_T_target_source[l] = layer_transform(out.steps[l]);
      details->source_keypoints[l] = to_points(out.source[l].keypoints[0]);
      details->target_keypoints[l] = to_points(out.target[l].keypoints[0]);
    }
    const std::vector<Eigen::Vector3f> xs = to_points(out.steps[2].source[0]);
    const std::vector<Eigen::Vector3f> ys = to_points(out.steps[2].correspondence[0]);
    const auto c = out.steps[2].confidence[0].to(torch::kCPU, torch::kDouble).contiguous();
    const double* cp = c.data_ptr<double>();
    details->coarse_matches.resize(xs.size());
    for (std::size_t i = 0; i < xs.size(); ++i)
      details->coarse_matches[i] = {xs[i].cast<double>(), ys[i].cast<double>(), cp[i]};
  }
  return r;
}

std::pair<PointCloud, PointCloud> HDMNetRegistration::prepare(const PointCloud& source,
                                                              const PointCloud& target) const {
  PreprocessOptions p = preprocessing();
  PointCloud s = preprocess(source, p);
  p.seed += 1;
  PointCloud t = preprocess(target, p);
  return {std::move(s), std::move(t)};
}

RegistrationResult HDMNetRegistration::register_scans(const PointCloud& source, const PointCloud& target) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto [s, t] = prepare(source, target);
  const double prep_ms = ms_since(t0);
  RegistrationResult r = register_pair(s, t);
  r.stage_times_ms["preprocess"] = prep_ms;
  r.stage_times_ms["network"] = r.method_time_ms;
  return r;
}

RegistrationDetails HDMNetRegistration::register_scans_detailed(const PointCloud& source, const PointCloud& target) {
  const auto t0 = std::chrono::steady_clock::now();
  RegistrationDetails d;
  std::tie(d.source, d.target) = prepare(source, target);
  const double prep_ms = ms_since(t0);
  d.result = run(d.source, d.target, &d);
  d.result.stage_times_ms["preprocess"] = prep_ms;
  d.result.stage_times_ms["network"] = d.result.method_time_ms;
  return d;
}

}  // namespace hdmnet::model
