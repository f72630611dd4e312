#include "nuscenes_writer.h"

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/io/atomic_file.h"

namespace hdmnet::sim::detail {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

uint64_t splitmix(uint64_t x) { return splitmix64(x); }

uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// nuScenes stores quaternions as [w, x, y, z] and translations in metres.
json rotation_json(const Transform& T) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return json::array({q.w(), q.x(), q.y(), q.z()});
}
json translation_json(const Transform& T) {
  return json::array({T.translation().x(), T.translation().y(), T.translation().z()});
}

void write_table(const fs::path& dir, const std::string& name, const json& rows) {
  io::write_file_atomically((dir / (name + ".json")).string(), rows.dump(1, '\t') + "\n");
}

}  // namespace

std::string nuscenes_token(uint64_t seed, const std::string& kind, int64_t a, int64_t b) {
  const uint64_t h1 =
      splitmix(seed ^ fnv1a(kind) ^ splitmix(static_cast<uint64_t>(a)) ^ (splitmix(static_cast<uint64_t>(b)) << 1));
  const uint64_t h2 = splitmix(h1 ^ 0x5EED5EED5EED5EEDull);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(h1),
                static_cast<unsigned long long>(h2));
  return buf;
}

namespace {

struct Tables {
  json log = json::array(), sensor = json::array(), calibrated = json::array(), scene = json::array(),
       sample = json::array(), sample_data = json::array(), ego_pose = json::array();
};

// Tokens of one scene's rows.
struct SceneTokens {
  uint64_t seed = 0;
  int64_t s = 0;  ///< the scene's index
  std::string log, calibrated_sensor, scene;
};

// Samples: the key frames, chained by prev / next. Returns their tokens; `keys` are the key frames' sweep indices.
std::vector<std::string> add_samples(Tables& t, const NuscenesScene& sc, const SceneTokens& tk,
                                     const std::vector<std::size_t>& keys) {
  std::vector<std::string> tokens(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k)
    tokens[k] = nuscenes_token(tk.seed, "sample", tk.s, static_cast<int64_t>(k));
  for (std::size_t k = 0; k < keys.size(); ++k)
    t.sample.push_back({{"token", tokens[k]},
                        {"timestamp", sc.sweeps[keys[k]].timestamp_us},
                        {"prev", k > 0 ? tokens[k - 1] : ""},
                        {"next", k + 1 < keys.size() ? tokens[k + 1] : ""},
                        {"scene_token", tk.scene}});
  return tokens;
}

// Sample data and ego poses: every sweep, chained; a non-key sweep belongs to the key frame closest in time.
void add_sweeps(Tables& t, const NuscenesScene& sc, const SceneTokens& tk, const std::vector<std::size_t>& keys,
                const std::vector<std::string>& sample_tokens) {
  std::vector<std::string> sd_tokens(sc.sweeps.size());
  for (std::size_t k = 0; k < sc.sweeps.size(); ++k)
    sd_tokens[k] = nuscenes_token(tk.seed, "sample_data", tk.s, static_cast<int64_t>(k));
  for (std::size_t k = 0; k < sc.sweeps.size(); ++k) {
    const NuscenesSweep& sw = sc.sweeps[k];
    std::size_t nearest = 0;
    for (std::size_t q = 1; q < keys.size(); ++q)
      if (std::llabs(sc.sweeps[keys[q]].timestamp_us - sw.timestamp_us) <
          std::llabs(sc.sweeps[keys[nearest]].timestamp_us - sw.timestamp_us))
        nearest = q;
    const std::string ep_token = nuscenes_token(tk.seed, "ego_pose", tk.s, static_cast<int64_t>(k));
    t.ego_pose.push_back({{"token", ep_token},
                          {"timestamp", sw.timestamp_us},
                          {"rotation", rotation_json(sw.T_global_ego)},
                          {"translation", translation_json(sw.T_global_ego)}});
    t.sample_data.push_back({{"token", sd_tokens[k]},
                             {"sample_token", sample_tokens[nearest]},
                             {"ego_pose_token", ep_token},
                             {"calibrated_sensor_token", tk.calibrated_sensor},
                             {"timestamp", sw.timestamp_us},
                             {"fileformat", "pcd"},
                             {"is_key_frame", sw.key_frame},
                             {"height", 0},
                             {"width", 0},
                             {"filename", sw.filename},
                             {"prev", k > 0 ? sd_tokens[k - 1] : ""},
                             {"next", k + 1 < sc.sweeps.size() ? sd_tokens[k + 1] : ""}});
  }
}

}  // namespace

void write_nuscenes_tables(const std::string& root, const std::string& version, uint64_t seed,
                           const std::vector<NuscenesScene>& scenes) {
  const fs::path dir = fs::path(root) / version;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw FileError(dir.string(), "cannot create the tables folder: " + ec.message());
  const std::string sensor_token = nuscenes_token(seed, "sensor", 0);
  Tables t;
  t.sensor.push_back({{"token", sensor_token}, {"channel", "LIDAR_TOP"}, {"modality", "lidar"}});
  for (std::size_t si = 0; si < scenes.size(); ++si) {
    const NuscenesScene& sc = scenes[si];
    const auto s = static_cast<int64_t>(si);
    const SceneTokens tk{seed, s, nuscenes_token(seed, "log", s), nuscenes_token(seed, "calibrated_sensor", s),
                         nuscenes_token(seed, "scene", s)};
    t.log.push_back({{"token", tk.log},
                     {"logfile", sc.log_name},
                     {"vehicle", "hdmnet-sim"},
                     {"date_captured", "2018-08-01"},
                     {"location", sc.location}});
    t.calibrated.push_back({{"token", tk.calibrated_sensor},
                            {"sensor_token", sensor_token},
                            {"translation", translation_json(sc.T_ego_lidar)},
                            {"rotation", rotation_json(sc.T_ego_lidar)},
                            {"camera_intrinsic", json::array()}});
    std::vector<std::size_t> keys;
    for (std::size_t k = 0; k < sc.sweeps.size(); ++k)
      if (sc.sweeps[k].key_frame) keys.push_back(k);
    if (keys.empty()) throw Error("write_nuscenes_tables: scene " + sc.name + " has no key frames");
    const std::vector<std::string> sample_tokens = add_samples(t, sc, tk, keys);
    add_sweeps(t, sc, tk, keys, sample_tokens);
    t.scene.push_back({{"token", tk.scene},
                       {"log_token", tk.log},
                       {"nbr_samples", keys.size()},
                       {"first_sample_token", sample_tokens.front()},
                       {"last_sample_token", sample_tokens.back()},
                       {"name", sc.name},
                       {"description", sc.description}});
  }
  write_table(dir, "log", t.log);
  write_table(dir, "sensor", t.sensor);
  write_table(dir, "calibrated_sensor", t.calibrated);
  write_table(dir, "ego_pose", t.ego_pose);
  write_table(dir, "sample_data", t.sample_data);
  write_table(dir, "sample", t.sample);
  write_table(dir, "scene", t.scene);
}

}  // namespace hdmnet::sim::detail
