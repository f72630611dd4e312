#include "hdmnet/model/hdmnet_registration.h"

#include <torch/torch.h>

#include <cmath>
#include <cstdio>

#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/geometry/beam_spacing.h"
#include "hdmnet/geometry/transform.h"
#include "hdmnet/io/file_fingerprint.h"
#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/runtime.h"

namespace hdmnet::model {

namespace fs = std::filesystem;

namespace {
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

// One layer's (R, t) of batch element b as a Transform.
Transform layer_transform(const RegistrationStep& step, int64_t b = 0) {
  const auto R = step.R[b].to(torch::kCPU, torch::kDouble).contiguous();
  const auto t = step.t[b].to(torch::kCPU, torch::kDouble).contiguous();
  const double* r = R.data_ptr<double>();
  const double* v = t.data_ptr<double>();
  Transform T = Transform::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = r[3 * i + j];
    T.translation()(i) = v[i];
  }
  return T;
}
}  // namespace

Transform sensor_mounting(const std::string& name) {
  Transform M = Transform::Identity();
  if (name == "kitti") return M;
  if (name == "nuscenes") {
    // LIDAR_TOP's forward is its +y: the network's x = sensor y, y = -sensor x.
    M.linear() = geometry::rotation_from_ypr(-M_PI / 2, 0, 0);
    return M;
  }
  throw Error("unknown sensor mounting '" + name + "' (known: kitti, nuscenes)");
}

std::string shipped_model_name(const std::string& sensor) {
  if (sensor == "hdl64e" || sensor == "kitti") return kShippedModelName;
  if (sensor == "nuscenes") return "hdmnet_hdl32e.pt";
  return "hdmnet_" + sensor + ".pt";
}

namespace {
// The mounting of the scans a checkpoint was trained for: its metadata "sensor_mounting", kitti when absent.
std::string mounting_in(const nlohmann::json& metadata) {
  return metadata.value("sensor_mounting", std::string("kitti"));
}
}  // namespace

std::string model_sensor_mounting(const std::string& path) {
  return path.empty() ? "kitti" : mounting_in(read_checkpoint_info(path).metadata);
}

std::map<std::string, double> model_metadata_numbers(const std::string& path, const std::string& key) {
  std::map<std::string, double> numbers;
  if (path.empty()) return numbers;
  const nlohmann::json metadata = read_checkpoint_info(path).metadata;
  const auto it = metadata.find(key);
  if (it == metadata.end() || !it->is_object()) return numbers;
  for (const auto& [name, value] : it->items())
    if (value.is_number()) numbers[name] = value.get<double>();
  return numbers;
}

std::string find_shipped_model(const std::vector<fs::path>& dirs, const std::string& file_name) {
  std::error_code ec;
  for (const auto& d : dirs) {
    const fs::path c = d / file_name;
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
  }
  return {};
}

bool checkpoint_is_trained(const std::string& path) { return !path.empty() && read_checkpoint_info(path).trained(); }

namespace {
std::string describe_text(const std::string& path, bool trained) {
  if (!trained)
    return std::string("RANDOM WEIGHTS (") + (path.empty() ? "no trained model found" : path) +
           "): its estimates are meaningless until it is given a trained model";
  return "trained model " + path;
}
}  // namespace

std::string describe_model(const std::string& path) { return describe_text(path, checkpoint_is_trained(path)); }
std::string describe_model(const std::string& path, bool trained) { return describe_text(path, trained); }

std::string model_id(const std::string& path) {
  if (path.empty()) return "random weights";
  const CheckpointInfo info = read_checkpoint_info(path);
  // file_fingerprint is "fnv1a64:<hash>:<size>"; the id keeps the hash.
  const std::string fingerprint = io::file_fingerprint(path);
  const std::string hash = fingerprint.substr(0, fingerprint.rfind(':'));
  if (!info.trained()) return "untrained, " + hash;
  const auto step = info.metadata.find("step");
  if (step == info.metadata.end() || !step->is_number_integer()) return "trained, " + hash;
  return "step " + std::to_string(step->get<long long>()) + ", " + hash;
}

void write_checkpoint_with_metadata(const std::string& in_path, const std::string& out_path, const std::string& key,
                                    const std::string& value_json) {
  nlohmann::json value;
  try {
    value = nlohmann::json::parse(value_json);
  } catch (const nlohmann::json::exception& e) {
    throw Error("checkpoint metadata '" + key + "': not valid JSON: " + e.what());
  }
  CheckpointInfo info;
  HDMNet net = load_checkpoint(in_path, torch::kCPU, &info);
  info.metadata[key] = value;
  save_checkpoint(out_path, net, info.metadata);
}

struct HDMNetRegistration::Impl {
  HDMNetRegistrationOptions options;
  CheckpointInfo info;
  torch::Device device{torch::kCPU};
  HDMNet net{nullptr};
  double min_confidence = 0;
  std::string min_confidence_source = "none calibrated";
  double accept_confidence = std::numeric_limits<double>::quiet_NaN();
  /// From the scans' axes to the network's: T_network_kitti * T_kitti_sensor.
  Transform T_network_scan = Transform::Identity();
  bool mounted = false;  ///< T_network_scan is not the identity
  /// The sensor the model was trained for, and its beams' spacing (beam_spacing_deg of its elevation table).
  std::string sensor_name;
  double sensor_spacing_deg = std::numeric_limits<double>::quiet_NaN();

  /// A cloud as the network takes it: in the axes it was trained in (the mounting applied), on the device.
  torch::Tensor input(const PointCloud& cloud) const {
    return to_tensor(mounted ? transformed(cloud, T_network_scan) : cloud, device);
  }
  /// The fine layers' test-time controls for a target as the network takes it ([1, N, 3]): the passes, and the view
  /// limit when the options ask for one (the network's axes keep the sensor at the origin, z up).
  FineControls fine_controls(const torch::Tensor& target_in) const {
    FineControls fine;
    fine.passes = options.fine_passes;
    if (options.view_margin_deg > 0) fine.view_limit = top_of_view(target_in) - options.view_margin_deg * M_PI / 180;
    return fine;
  }
  /// An estimate in the network's axes back in the scans': M^-1 T' M.
  Transform in_scan_axes(const Transform& T) const {
    return mounted ? Transform(T_network_scan.inverse() * T * T_network_scan) : T;
  }
  /// An estimate in the scans' axes in the network's: M T M^-1 (in_scan_axes undone).
  Transform in_network_axes(const Transform& T) const {
    return mounted ? Transform(T_network_scan * T * T_network_scan.inverse()) : T;
  }
  Eigen::Vector3f point_in_scan_axes(const Eigen::Vector3f& p) const {
    return mounted ? (T_network_scan.inverse() * p.cast<double>()).cast<float>() : p;
  }

  /// register_pair's forward pass; fills `details` (keypoints, matches) when given; the fine layers start at
  /// `fine_start` (scans' axes) when given.
  RegistrationResult run(const PointCloud& source, const PointCloud& target, RegistrationDetails* details,
                         const std::optional<Transform>& fine_start = std::nullopt);
  /// The result of batch element b: estimate, confidence, and valid / declined by the threshold.
  RegistrationResult result_of(const HDMNetOutput& out, int64_t b) const;
  void check_size(const PointCloud& cloud, const char* what) const;
};

HDMNetRegistration::HDMNetRegistration(const HDMNetRegistrationOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  if (!(options.view_margin_deg >= 0 && options.view_margin_deg < 90))
    throw Error("hdmnet: view_margin_deg must be in [0, 90) degrees (0: no view limit), got " +
                std::to_string(options.view_margin_deg));
  if (options.fine_passes < 0)
    throw Error("hdmnet: fine_passes must be at least 1 (or 0: the model's own), got " +
                std::to_string(options.fine_passes));
  m.options = options;
  m.device = torch::Device(options.device);
  if (!options.model_path.empty()) {
    m.net = load_checkpoint(options.model_path, m.device, &m.info);
  } else {
    const ScopedTorchSeed seed(options.seed);  // the random initialisation, without touching the caller's stream
    m.info.options = HDMNetOptions::paper();
    m.info.metadata = {{"trained", false}};
    m.net = HDMNet(m.info.options);
    m.net->to(m.device);
  }
  if (options.keypoints != std::array<int, 3>{}) {
    HDMNetOptions sampled = m.net->options();
    for (std::size_t l = 0; l < 3; ++l) {
      if (options.keypoints[l] < 0)
        throw Error("hdmnet: keypoints must be positive (or 0: the model's), got " +
                    std::to_string(options.keypoints[l]) + " for layer " + std::to_string(l + 1));
      if (options.keypoints[l] > 0) sampled.layers[l].num_keypoints = options.keypoints[l];
    }
    m.net = with_sampling(m.net, sampled);  // validates the counts (each layer at most its input)
    m.info.options = sampled;
  }
  m.net->eval();
  if (m.options.fine_passes == 0) {
    m.options.fine_passes = m.info.metadata.value(kFinePassesMetadataKey, 1);
    if (m.options.fine_passes < 1)
      throw FileError(options.model_path,
                      "metadata fine_passes must be at least 1, got " + std::to_string(m.options.fine_passes));
  }
  const std::string axes = m.info.metadata.value("sensor_axes", std::string("kitti"));
  const Transform T_kitti_sensor =
      options.T_kitti_sensor ? *options.T_kitti_sensor : sensor_mounting(mounting_in(m.info.metadata));
  m.T_network_scan = sensor_mounting(axes).inverse() * T_kitti_sensor;
  m.mounted = !m.T_network_scan.isApprox(Transform::Identity(), 1e-12);
  if (m.info.metadata.contains("sensor")) {
    const auto& sensor = m.info.metadata.at("sensor");
    m.sensor_name = sensor.value("name", std::string("unnamed"));
    if (sensor.contains("elevations_deg"))
      m.sensor_spacing_deg = geometry::beam_spacing_deg(sensor.at("elevations_deg").get<std::vector<double>>());
  } else if (m.info.metadata.value("trained", false) && !m.info.metadata.contains("sensor_mounting")) {
    // Checkpoints from before the trainer recorded its sensor (and its mounting) were trained on simulated HDL-64E
    // scans (beams 1/3 and 0.52 deg apart in its upper and lower block: the hdl64e profile's median gap is 0.5 deg).
    // A newer one without a sensor was trained on real scans of a sensor not named: nothing to compare with.
    m.sensor_name = "hdl64e";
    m.sensor_spacing_deg = 0.5;
  }
  if (!std::isnan(options.min_confidence)) {
    if (!(options.min_confidence >= 0)) throw Error("hdmnet: min_confidence must be >= 0 (or NaN for the model's)");
    m.min_confidence = options.min_confidence;
    m.min_confidence_source = "given";
  } else if (m.info.metadata.contains(kValidityMetadataKey)) {
    const auto& v = m.info.metadata.at(kValidityMetadataKey);
    m.min_confidence = v.value("min_confidence", 0.0);
    m.min_confidence_source = v.value("description", std::string("calibrated"));
  }
  if (m.info.metadata.contains(kValidityMetadataKey))
    m.accept_confidence =
        m.info.metadata.at(kValidityMetadataKey).value("accept_confidence", std::numeric_limits<double>::quiet_NaN());
}

std::string HDMNetRegistration::check_scan(const PointCloud& raw_scan) const {
  const Impl& m = *impl_;
  if (std::isnan(m.sensor_spacing_deg)) return {};
  const double seen = geometry::beam_spacing_deg(raw_scan);
  if (std::isnan(seen)) return {};
  constexpr double kAlike = 1.5;  // a 64-beam sensor against a 32-beam one differs by 2.7 (0.5 against 1.33 deg)
  const double ratio = seen / m.sensor_spacing_deg;
  if (ratio <= kAlike && ratio >= 1.0 / kAlike) return {};
  char text[320];
  std::snprintf(text, sizeof text,
                "the scan's beams are %.2f deg apart, those of the model's sensor (%s) %.2f deg: the model was made "
                "for another sensor and may register these scans worse (a model for yours: docs/guide/your_data.md)",
                seen, m.sensor_name.c_str(), m.sensor_spacing_deg);
  return text;
}

const std::string& HDMNetRegistration::sensor_name() const { return impl_->sensor_name; }

double HDMNetRegistration::accept_confidence() const { return impl_->accept_confidence; }
int HDMNetRegistration::fine_passes() const { return impl_->options.fine_passes; }
const Transform& HDMNetRegistration::T_network_scan() const { return impl_->T_network_scan; }

double HDMNetRegistration::min_confidence() const { return impl_->min_confidence; }
const std::string& HDMNetRegistration::min_confidence_source() const { return impl_->min_confidence_source; }

HDMNetRegistration::~HDMNetRegistration() = default;
HDMNetRegistration::HDMNetRegistration(HDMNetRegistration&&) noexcept = default;
HDMNetRegistration& HDMNetRegistration::operator=(HDMNetRegistration&&) noexcept = default;

bool HDMNetRegistration::trained() const { return impl_->info.trained(); }
const std::string& HDMNetRegistration::model_path() const { return impl_->options.model_path; }

std::string HDMNetRegistration::variant() const { return impl_->net->options().variant(); }

std::string HDMNetRegistration::describe() const { return describe_text(impl_->options.model_path, trained()); }

geometry::PreprocessOptions HDMNetRegistration::preprocessing() const {
  geometry::PreprocessOptions p;
  p.voxel_size_m = impl_->info.options.voxel_size_m;
  p.num_points = static_cast<std::size_t>(impl_->info.options.num_points);
  p.seed = impl_->options.seed;
  return p;
}

RegistrationResult HDMNetRegistration::register_pair(const PointCloud& source, const PointCloud& target) {
  return impl_->run(source, target, nullptr);
}

void HDMNetRegistration::Impl::check_size(const PointCloud& cloud, const char* what) const {
  const auto n = static_cast<std::size_t>(info.options.num_points);
  if (cloud.size() != n)
    throw Error(std::string("hdmnet: the network takes ") + std::to_string(n) + " points per cloud, the " + what +
                " has " + std::to_string(cloud.size()) + " (preprocess with preprocessing() first)");
}

RegistrationResult HDMNetRegistration::Impl::result_of(const HDMNetOutput& out, int64_t b) const {
  RegistrationResult r;
  r.T_target_source = in_scan_axes(layer_transform(out.steps[0], b));
  // Confidence: the mean of the layer-1 correspondence confidences. (The share of coarse correspondences the estimate
  // agrees with, within 1 m, separated failures worse on the simulated validation pairs and declined 11 of 41 good
  // real pairs: docs/experiments.md "The validity flag's calibration".)
  r.confidence = out.steps[0].confidence[b].mean().item<double>();
  r.inliers = static_cast<std::size_t>((out.steps[0].confidence[b] > 0.5).sum().item<int64_t>());
  r.message = info.trained() ? "" : "random weights";
  if (!r.T_target_source.matrix().allFinite()) {
    r.valid = false;
    r.message = "the weighted Kabsch solution is not finite";
  } else if (r.confidence < min_confidence) {
    // The calibrated threshold: below it, most results on the calibration pairs were failures.
    r.valid = false;
    r.declined = true;
    char buf[200];
    std::snprintf(buf, sizeof buf, "confidence %.4g is below the threshold %.4g (%s): likely failed", r.confidence,
                  min_confidence, min_confidence_source.c_str());
    r.message = buf;
  } else {
    r.valid = true;
  }
  return r;
}

RegistrationResult HDMNetRegistration::Impl::run(const PointCloud& source, const PointCloud& target,
                                                 RegistrationDetails* details,
                                                 const std::optional<Transform>& fine_start) {
  check_size(source, "source");
  check_size(target, "target");
  const auto t0 = SteadyClock::now();
  torch::InferenceMode guard;
  std::optional<FineStart> start;
  if (fine_start) {
    const Transform T = in_network_axes(*fine_start);
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> R = T.linear().cast<float>();
    const Eigen::Vector3f t = T.translation().cast<float>();
    start = FineStart{torch::from_blob(const_cast<float*>(R.data()), {1, 3, 3}, torch::kFloat).clone().to(device),
                      torch::from_blob(const_cast<float*>(t.data()), {1, 3}, torch::kFloat).clone().to(device)};
  }
  const torch::Tensor target_in = input(target);
  auto [s, t] = net->features(input(source), target_in);
  FineControls fine = fine_controls(target_in);
  fine.start = start ? &*start : nullptr;
  const HDMNetOutput out = net->register_pyramids(std::move(s), std::move(t), nullptr, fine);
  RegistrationResult r = result_of(out, 0);
  r.timings.method_ms = r.timings.network_ms = ms_since(t0);
  if (details) {
    // The network works in the clouds' own coordinates (preprocessing neither centres nor scales), so its
    // keypoints and correspondences need no mapping back other than the sensor's mounting.
    auto points = [this](const torch::Tensor& xyz) {
      std::vector<Eigen::Vector3f> v = to_points(xyz);
      for (auto& p : v) p = point_in_scan_axes(p);
      return v;
    };
    for (std::size_t l = 0; l < 3; ++l) {
      details->layer_T_target_source[l] = in_scan_axes(layer_transform(out.steps[l]));
      details->source_keypoints[l] = points(out.source[l].keypoints[0]);
      details->target_keypoints[l] = points(out.target[l].keypoints[0]);
    }
    auto matches = [&](const RegistrationStep& step) {
      const std::vector<Eigen::Vector3f> xs = points(step.source[0]);
      const std::vector<Eigen::Vector3f> ys = points(step.correspondence[0]);
      const auto c = step.kabsch_weight()[0].to(torch::kCPU, torch::kDouble).contiguous();
      const double* cp = c.data_ptr<double>();
      std::vector<KeypointMatch> m(xs.size());
      for (std::size_t i = 0; i < xs.size(); ++i) m[i] = {xs[i].cast<double>(), ys[i].cast<double>(), cp[i]};
      return m;
    };
    details->coarse_matches = matches(out.steps[2]);
    details->fine_matches = {matches(out.steps[0]), matches(out.steps[1])};
  }
  return r;
}

std::vector<RegistrationResult> HDMNetRegistration::register_sources(const std::vector<PointCloud>& sources,
                                                                     const PointCloud& target, std::size_t batch_size) {
  Impl& m = *impl_;
  m.check_size(target, "target");
  for (const PointCloud& s : sources) m.check_size(s, "source");
  if (batch_size == 0) throw Error("hdmnet: register_sources needs a batch size of at least 1");
  torch::InferenceMode guard;
  const auto t0 = SteadyClock::now();
  const torch::Tensor target_in = m.input(target);
  const PyramidOutput target_pyramid = m.net->pyramid_features(target_in);
  const FineControls fine = m.fine_controls(target_in);
  std::vector<RegistrationResult> results;
  results.reserve(sources.size());
  for (std::size_t begin = 0; begin < sources.size(); begin += batch_size) {
    const std::size_t end = std::min(sources.size(), begin + batch_size);
    const auto B = static_cast<int64_t>(end - begin);
    std::vector<torch::Tensor> batch;
    for (std::size_t i = begin; i < end; ++i) batch.push_back(m.input(sources[i]));
    // The target's pyramid, shared by every source of the batch (a view; the matching only reads it).
    PyramidOutput target_b;
    for (std::size_t l = 0; l < 3; ++l) {
      const PyramidLevel& t = target_pyramid[l];
      target_b[l] = {t.keypoints.expand({B, -1, -1}), t.sigma.expand({B, -1}), t.descriptors.expand({B, -1, -1}),
                     t.features.expand({B, -1, -1})};
    }
    FineControls fine_b = fine;
    if (fine.view_limit.defined()) fine_b.view_limit = fine.view_limit.expand({B});
    const HDMNetOutput out =
        m.net->register_pyramids(m.net->pyramid_features(torch::cat(batch, 0)), target_b, nullptr, fine_b);
    for (int64_t b = 0; b < B; ++b) results.push_back(m.result_of(out, b));
  }
  // Each hypothesis is charged an equal share of the whole call (the target's pyramid included).
  const double share_ms = sources.empty() ? 0.0 : ms_since(t0) / static_cast<double>(sources.size());
  for (RegistrationResult& r : results) r.timings.method_ms = r.timings.network_ms = share_ms;
  return results;
}

RegistrationDetails HDMNetRegistration::register_scans_detailed(const PointCloud& source, const PointCloud& target,
                                                                const std::optional<Transform>& fine_start) {
  const auto t0 = SteadyClock::now();
  RegistrationDetails d;
  geometry::PreparedPair in = prepare_pair(source, target, preprocessing());
  d.source = std::move(in.source);
  d.target = std::move(in.target);
  const double prep_ms = ms_since(t0);
  d.result = impl_->run(d.source, d.target, &d, fine_start);
  d.result.timings.preprocess_ms = prep_ms;
  d.result.timings.end_to_end_ms = prep_ms + d.result.timings.method_ms;
  return d;
}

}  // namespace hdmnet::model
