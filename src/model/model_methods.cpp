// HDMNet in a method registry (include/hdmnet/model/methods.h).
#include "hdmnet/model/methods.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <limits>

#include "hdmnet/core/error.h"
#include "hdmnet/io/file_fingerprint.h"
#include "hdmnet/model/hdmnet_registration.h"

namespace hdmnet {

model::HDMNetRegistrationOptions model::registration_options(MethodConfig& c) {
  HDMNetRegistrationOptions o;
  o.model_path = c.get_string("model", "");  // `hdmnet eval --model PATH` sets hdmnet.model
  // The path alone would let `eval` resume another model's records after the file was replaced (or recalibrated).
  if (!o.model_path.empty()) c.record_derived("model_fingerprint", io::file_fingerprint(o.model_path));
  o.device = c.get_string("device", "cpu");
  o.seed = c.seed;
  // NaN = the checkpoint's calibrated threshold (hdmnet calibrate); 0 = never decline.
  o.min_confidence = c.get_double("min_confidence", std::numeric_limits<double>::quiet_NaN());
  // The scans' axes: kitti (x forward) or nuscenes (LIDAR_TOP, x right); `hdmnet eval --dataset nuscenes` sets it.
  // Unset: the axes of the scans the model was made for (read with its weights).
  const std::string mounting = c.get_string("sensor_mounting", "");
  if (!mounting.empty()) o.T_kitti_sensor = sensor_mounting(mounting);
  o.fine_passes = c.get_int("fine_passes", 0);  // 0: the model's own (hdmnet calibrate --fine-passes)
  // The fine layers' view limit: the margin (deg) below the top of the target's view; 0 or absent: none.
  o.view_margin_deg = c.get_double("view_margin_deg", 0.0);
  // keypoints=N1/N2/N3: each layer's keypoints at test time (0 or absent: the model's).
  const std::string keypoints = c.get_string("keypoints", "");
  if (!keypoints.empty()) {
    std::vector<std::string> parts(1);
    for (char ch : keypoints) {
      if (ch == '/')
        parts.emplace_back();
      else
        parts.back().push_back(ch);
    }
    const bool counts = parts.size() == 3 && std::all_of(parts.begin(), parts.end(), [](const std::string& p) {
                          return !p.empty() && p.size() < 8 && std::all_of(p.begin(), p.end(), ::isdigit);
                        });
    if (!counts)
      throw Error("hdmnet: keypoints should be three counts N1/N2/N3 (0 keeps the model's), got '" + keypoints + "'");
    for (std::size_t l = 0; l < 3; ++l) o.keypoints[l] = std::stoi(parts[l]);
  }
  return o;
}

void add_model_methods(MethodRegistry& registry) {
  registry.add("hdmnet", "HDMNet", [](MethodConfig& c) -> std::unique_ptr<RegistrationMethod> {
    auto method = std::make_unique<model::HDMNetRegistration>(model::registration_options(c));
    if (!method->trained()) std::fprintf(stderr, "hdmnet: warning: %s\n", method->describe().c_str());
    return method;
  });
}

}  // namespace hdmnet
