// HDMNet as a registration method: the C++ API for two in-memory clouds, and the RegistrationMethod that
// `hdmnet eval` and `hdmnet register` use. Free of LibTorch's headers (the network lives behind a pimpl), so that
// a program that registers scans compiles without them.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hdmnet/registration/registration.h"
#include "hdmnet/registration/registration_details.h"

namespace hdmnet::model {

struct HDMNetRegistrationOptions {
  /// Checkpoint. Empty: random weights seeded by `seed`, and describe() says so (front ends resolve the shipped
  /// model themselves: find_shipped_model).
  std::string model_path;
  std::string device = "cpu";
  uint64_t seed = 0;  ///< sampling seed (and the random initialisation when there are no weights)
  /// Results whose confidence is below this are declined (valid = false, declined = true, the reason in message).
  /// NaN: the threshold calibrated with the checkpoint (`hdmnet calibrate`; none = never decline); 0: never decline.
  double min_confidence = std::numeric_limits<double>::quiet_NaN();
  /// The sensor's mounting: the rigid motion from the scans' axes to KITTI's (x forward, y left, z up, origin at
  /// the sensor). With the checkpoint's own axes (metadata "sensor_axes", written by the trainer: kitti, or
  /// nuscenes for a model trained on nuScenes-layout data), the clouds are turned into the axes the network was
  /// trained in and the estimate turned back (T = M^-1 T' M), so the result is in the scans' own frames.
  /// sensor_mounting("nuscenes") for nuScenes' LIDAR_TOP (x right, y forward). Unset: the mounting of the scans of
  /// the sensor the model was made for (sensor_mounting(model_sensor_mounting(model_path)), read with the weights).
  std::optional<Transform> T_kitti_sensor;
  /// Passes of the fine layers (HDMNet::forward's fine_passes): 1 as trained; more rerun layers 2 and 1 from their
  /// own estimate (docs/experiments.md "Test-time passes of the fine layers"). 0: the model's own (metadata
  /// kFinePassesMetadataKey, chosen on its simulated validation pairs and stored by `hdmnet calibrate
  /// --fine-passes`), 1 for a model without one.
  int fine_passes = 0;
  /// The view limit of the fine layers (test-time, untrained; 0: none, as trained). Above the top of the target's
  /// view (the elevation 99% of its points more than 5 m away lie below: model::top_of_view) less this margin
  /// (degrees), the source keypoints the target would see are left out of the fine layers' Kabsch steps: the target
  /// has keypoints only below them, and their correspondences come out low (docs/experiments.md "The top of the
  /// target's view").
  double view_margin_deg = 0;
  /// Keypoints of layers 1, 2, 3 at test time (the weights do not depend on them: HDMNet's with_sampling); 0 keeps
  /// the model's own count for that layer.
  std::array<int, 3> keypoints{};
};

/// A named mounting for HDMNetRegistrationOptions::T_kitti_sensor: "kitti" (identity) or "nuscenes" (LIDAR_TOP: a
/// yaw of -90 deg, x right and y forward). Throws Error naming the known ones otherwise.
Transform sensor_mounting(const std::string& name);

/// The checkpoint metadata key of the calibrated validity threshold: {"min_confidence": t, "pairs": n, ...}.
inline constexpr const char* kValidityMetadataKey = "validity";

/// The checkpoint metadata key of the model's number of fine passes (HDMNetRegistrationOptions::fine_passes).
inline constexpr const char* kFinePassesMetadataKey = "fine_passes";

/// The checkpoint metadata key of the verification's thresholds calibrated for the model (`hdmnet calibrate
/// --verification`): {"min_overlap": .., "max_slip_ratio": .., "max_turn_ratio": .., "min_constraint": .., ...}; a
/// threshold it leaves out declines nothing.
inline constexpr const char* kVerificationMetadataKey = "verification";
/// The numbers of a checkpoint's metadata object `key` (kVerificationMetadataKey), by name; empty when the
/// checkpoint has none, and for an empty path. Throws FileError naming an unreadable file.
std::map<std::string, double> model_metadata_numbers(const std::string& path, const std::string& key);

/// The shipped model's file name, models/hdmnet_kitti.pt in a checkout and share/hdmnet/models/ when installed.
inline constexpr const char* kShippedModelName = "hdmnet_kitti.pt";
/// The file name of the shipped model for a sensor, by its profile's name: kShippedModelName for hdl64e (KITTI's
/// sensor), hdmnet_NAME.pt for the others (hdmnet_hdl32e.pt). "kitti" and "nuscenes" name their datasets' sensors.
std::string shipped_model_name(const std::string& sensor);
/// The first of `dirs` that holds `file_name`, as a canonical path to that file; empty when none does.
std::string find_shipped_model(const std::vector<std::filesystem::path>& dirs,
                               const std::string& file_name = kShippedModelName);
/// The mounting of the scans of the sensor a checkpoint was trained for (metadata "sensor_mounting", which the
/// trainer writes: nuscenes for a model of nuScenes' LIDAR_TOP), the default of `sensor_mounting` in the method
/// registry; "kitti" when the checkpoint has none, and for an empty path. Throws FileError naming an unreadable file.
std::string model_sensor_mounting(const std::string& path);

/// True when `path` is a checkpoint marked as trained (reads its header only); false for an empty path. Throws
/// FileError naming the file when it cannot be read.
bool checkpoint_is_trained(const std::string& path);
/// "trained model <path>", or "RANDOM WEIGHTS (<path or: no trained model found>): ..." (HDMNetRegistration's
/// describe() without loading the weights).
std::string describe_model(const std::string& path);
/// The same text when the caller already knows whether the checkpoint is trained (no second read of its header).
std::string describe_model(const std::string& path, bool trained);
/// A model's id, as pictures, `hdmnet --version` and the model card name it: "step 10000, fnv1a64:cc81efb0259a5fe2"
/// (the training step in its metadata and the hash of the file's bytes, core/file_fingerprint.h), "untrained,
/// fnv1a64:..." for a checkpoint not marked as trained, "random weights" for an empty path. Throws FileError naming
/// the file when it cannot be read.
std::string model_id(const std::string& path);

/// Writes `in_path`'s weights and options to `out_path` (atomically; `out_path` may be `in_path`) with
/// metadata[key] = the JSON text `value_json`; the rest of the metadata is kept, a training run's extra archives
/// (optimizer state) are not. Throws FileError naming the file that cannot be read or written, Error on bad JSON.
void write_checkpoint_with_metadata(const std::string& in_path, const std::string& out_path, const std::string& key,
                                    const std::string& value_json);

class HDMNetRegistration : public RegistrationMethod {
 public:
  /// Loads the checkpoint (throws FileError naming it when it cannot be read).
  explicit HDMNetRegistration(const HDMNetRegistrationOptions& options);
  ~HDMNetRegistration() override;
  HDMNetRegistration(HDMNetRegistration&&) noexcept;
  HDMNetRegistration& operator=(HDMNetRegistration&&) noexcept;

  std::string name() const override { return "hdmnet"; }
  /// The checkpoint's architecture where it is not HDMNet's: "HRegNet coarse layer", or its ablations ("w/o DM,
  /// w/o mask", Table 2's names).
  std::string variant() const override;
  geometry::PreprocessOptions preprocessing() const override;
  /// Clouds already voxelised and sampled to preprocessing().num_points (prepare_pair with preprocessing()).
  RegistrationResult register_pair(const PointCloud& source, const PointCloud& target) override;
  /// A warning when the raw scan's beams (beam_spacing_deg) are more than 1.5 times closer or farther apart than
  /// those of the sensor the model was trained for (checkpoint metadata "sensor"; a trained checkpoint from before
  /// the trainer recorded its sensor and mounting saw HDL-64E scans); empty otherwise, when the model's sensor is
  /// not known (trained on real scans of a sensor not named), or when the scan shows no beams.
  std::string check_scan(const PointCloud& raw_scan) const override;
  /// The name of the model's sensor (metadata "sensor"; "hdl64e" for a trained checkpoint from before the trainer
  /// recorded it), empty when not known and for random weights.
  const std::string& sensor_name() const;
  /// Registers each of `sources` onto `target` (all preprocessed to preprocessing().num_points) in batches of
  /// `batch_size`, with the target's feature pyramid computed once: the hypotheses of the robust mode (other
  /// samplings, the source turned by a yaw). Result i is what register_pair(sources[i], target) returns, to float
  /// rounding; each is charged an equal share of the call's time.
  std::vector<RegistrationResult> register_sources(const std::vector<PointCloud>& sources, const PointCloud& target,
                                                   std::size_t batch_size = 4);
  /// hdmnet::register_scans (core/registration.h) plus what the network saw and matched (its input, keypoints of layers
  /// 1-3, every layer's correspondences with their confidences), in the scans' coordinates: for pictures.
  /// `fine_start` (a diagnostic, in the scans' axes): the fine layers start there instead of at the coarse estimate
  /// (HDMNet's FineStart); started at the ground truth, they show the error they make by themselves.
  RegistrationDetails register_scans_detailed(const PointCloud& source, const PointCloud& target,
                                              const std::optional<Transform>& fine_start = std::nullopt);

  /// True when the weights come from a trained checkpoint.
  bool trained() const;
  /// The checkpoint's path; empty for random weights.
  const std::string& model_path() const;
  /// "trained model <path>" or "RANDOM WEIGHTS (no trained model found): ..." for reports.
  std::string describe() const;
  /// The confidence below which results are declined (0: never), and where it came from ("calibrated on 480
  /// simulated validation pairs ...", "given", "none calibrated").
  double min_confidence() const;
  const std::string& min_confidence_source() const;
  /// The passes of the fine layers it runs (the option, or the model's own).
  int fine_passes() const;
  /// The calibrated median confidence of good registrations (`hdmnet calibrate`: the robust mode accepts a result
  /// this confident without trying more hypotheses); NaN when the checkpoint has none.
  double accept_confidence() const;
  /// From the scans' axes to the axes the network was trained in (the sensor mounting): a method built around the
  /// network does its own geometry in these, so that it treats every mounting alike.
  const Transform& T_network_scan() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hdmnet::model
