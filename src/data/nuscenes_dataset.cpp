#include "hdmnet/data/nuscenes_dataset.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <unordered_map>
#include <unordered_set>

#include "hdmnet/core/error.h"
#include "hdmnet/io/kitti.h"

namespace hdmnet {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The 1-based line of byte `offset` of a file (for JSON syntax errors).
int line_of_byte(const std::string& path, std::size_t offset) {
  std::ifstream in(path, std::ios::binary);
  int line = 1;
  char c;
  for (std::size_t i = 0; i < offset && in.get(c); ++i)
    if (c == '\n') ++line;
  return line;
}

/// Parses a table (a JSON array of records), keeping only the records `keep` accepts: records are tested as soon
/// as they are complete, so a filtered parse of a huge table holds only what it keeps.
template <typename Keep>
json read_table(const fs::path& dir, const std::string& name, Keep&& keep) {
  const std::string path = (dir / (name + ".json")).string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, fs::exists(path) ? "cannot open" : "no such file (a nuScenes table is missing)");
  std::size_t index = 0;
  json::parser_callback_t cb = [&](int depth, json::parse_event_t event, json& parsed) {
    if (depth == 1 && event == json::parse_event_t::object_end) {
      const std::size_t i = index++;
      return keep(parsed, i, path);
    }
    return true;
  };
  json table;
  try {
    table = json::parse(in, cb);
  } catch (const json::parse_error& e) {
    // e.byte is one past the character that broke the syntax.
    throw FileError(path, std::string("malformed JSON: ") + e.what(), line_of_byte(path, e.byte > 0 ? e.byte - 1 : 0));
  }
  if (!table.is_array()) throw FileError(path, "a nuScenes table must be a JSON array of records");
  return table;
}

const json& field(const json& rec, const char* key, std::size_t index, const std::string& path) {
  if (!rec.is_object()) throw FileError(path, "record " + std::to_string(index) + " is not a JSON object");
  const auto it = rec.find(key);
  if (it == rec.end()) {
    const auto tok = rec.find("token");
    throw FileError(path, "record " + std::to_string(index) +
                              (tok != rec.end() && tok->is_string() ? " (token " + tok->get<std::string>() + ")" : "") +
                              ": missing field '" + key + "'");
  }
  return *it;
}

std::string str(const json& rec, const char* key, std::size_t index, const std::string& path) {
  const json& v = field(rec, key, index, path);
  if (!v.is_string()) throw FileError(path, "record " + std::to_string(index) + ": '" + key + "' must be a string");
  return v.get<std::string>();
}

/// nuScenes poses: translation [x, y, z] in metres, rotation [w, x, y, z].
Transform pose_of(const json& rec, std::size_t index, const std::string& path) {
  const json& t = field(rec, "translation", index, path);
  const json& r = field(rec, "rotation", index, path);
  auto bad = [&](const std::string& why) { return FileError(path, "record " + std::to_string(index) + ": " + why); };
  if (!t.is_array() || t.size() != 3) throw bad("'translation' must be [x, y, z]");
  if (!r.is_array() || r.size() != 4) throw bad("'rotation' must be a quaternion [w, x, y, z]");
  for (const auto& v : t)
    if (!v.is_number()) throw bad("'translation' holds a non-number");
  for (const auto& v : r)
    if (!v.is_number()) throw bad("'rotation' holds a non-number");
  Eigen::Quaterniond q(r[0].get<double>(), r[1].get<double>(), r[2].get<double>(), r[3].get<double>());
  if (std::abs(q.norm() - 1.0) > 1e-3)
    throw bad("'rotation' is not a unit quaternion (norm " + std::to_string(q.norm()) + ")");
  Transform T = Transform::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
  return T;
}

// The calibrations of the channel's sensors (sensor, then calibrated_sensor), by calibrated_sensor token.
std::unordered_map<std::string, Transform> channel_calibrations(const fs::path& dir, const std::string& channel) {
  std::unordered_set<std::string> sensors;
  read_table(dir, "sensor", [&](const json& rec, std::size_t i, const std::string& path) {
    if (str(rec, "channel", i, path) == channel) sensors.insert(str(rec, "token", i, path));
    return false;
  });
  if (sensors.empty()) throw FileError((dir / "sensor.json").string(), "no sensor with channel " + channel);
  std::unordered_map<std::string, Transform> calibrations;
  read_table(dir, "calibrated_sensor", [&](const json& rec, std::size_t i, const std::string& path) {
    if (sensors.count(str(rec, "sensor_token", i, path)))
      calibrations[str(rec, "token", i, path)] = pose_of(rec, i, path);
    return false;
  });
  return calibrations;
}

// A key frame's sample_data record.
struct KeyFrameRow {
  std::string token, ego_pose, calibrated, filename;
  int64_t timestamp = 0;
};

// sample_data: the channel's key frames (those of a sensor in `calibrations`), by sample token; one per sample.
std::unordered_map<std::string, KeyFrameRow> key_frames_by_sample(
    const fs::path& dir, const std::unordered_map<std::string, Transform>& calibrations, const std::string& channel) {
  std::unordered_map<std::string, KeyFrameRow> key_by_sample;
  read_table(dir, "sample_data", [&](const json& rec, std::size_t i, const std::string& path) {
    const std::string cs = str(rec, "calibrated_sensor_token", i, path);
    if (!calibrations.count(cs)) return false;
    const json& key = field(rec, "is_key_frame", i, path);
    if (!key.is_boolean())
      throw FileError(path, "record " + std::to_string(i) + ": 'is_key_frame' must be true or false");
    if (!key.get<bool>()) return false;
    const json& ts = field(rec, "timestamp", i, path);
    if (!ts.is_number_integer())
      throw FileError(path, "record " + std::to_string(i) + ": 'timestamp' must be an integer (microseconds)");
    KeyFrameRow row{str(rec, "token", i, path), str(rec, "ego_pose_token", i, path), cs, str(rec, "filename", i, path),
                    ts.get<int64_t>()};
    const std::string sample = str(rec, "sample_token", i, path);
    if (!key_by_sample.emplace(sample, row).second)
      throw FileError(path,
                      "record " + std::to_string(i) + ": a second " + channel + " key frame for sample " + sample);
    return false;
  });
  return key_by_sample;
}

// ego_pose: the poses the key frames name, by token.
std::unordered_map<std::string, Transform> key_frame_poses(
    const fs::path& dir, const std::unordered_map<std::string, KeyFrameRow>& key_by_sample) {
  std::unordered_set<std::string> wanted_poses;
  for (const auto& [s, row] : key_by_sample) wanted_poses.insert(row.ego_pose);
  std::unordered_map<std::string, Transform> ego_poses;
  read_table(dir, "ego_pose", [&](const json& rec, std::size_t i, const std::string& path) {
    const std::string token = str(rec, "token", i, path);
    if (wanted_poses.count(token)) ego_poses[token] = pose_of(rec, i, path);
    return false;
  });
  return ego_poses;
}

// A sample's link in its scene's chain.
struct SampleRow {
  std::string next, scene;
};

// What the scenes' key frames are made of, read from the tables of one version.
struct Tables {
  fs::path dir;
  std::string root, channel;
  std::unordered_map<std::string, Transform> calibrations, ego_poses;
  std::unordered_map<std::string, KeyFrameRow> key_by_sample;
  std::unordered_map<std::string, SampleRow> samples;
};

// The key frames of the scene `name` (token `token`), following its sample chain from the sample `s`.
std::vector<NuscenesLidarFrame> scene_key_frames(const Tables& t, const std::string& token, const std::string& name,
                                                 std::string s) {
  const std::string sample_path = (t.dir / "sample.json").string();
  const std::string sd_path = (t.dir / "sample_data.json").string();
  std::vector<NuscenesLidarFrame> frames;
  std::set<std::string> seen;
  while (!s.empty()) {
    if (!seen.insert(s).second) throw FileError(sample_path, "the sample chain of scene " + name + " loops at " + s);
    const auto it = t.samples.find(s);
    if (it == t.samples.end())
      throw FileError(sample_path, "scene " + name + " names sample " + s + ", which is not in the table");
    if (it->second.scene != token)
      throw FileError(sample_path, "sample " + s + " is in the chain of scene " + name + " but belongs to scene " +
                                       it->second.scene);
    const auto kf = t.key_by_sample.find(s);
    if (kf == t.key_by_sample.end())
      throw FileError(sd_path, "sample " + s + " of scene " + name + " has no " + t.channel + " key frame");
    const auto ep = t.ego_poses.find(kf->second.ego_pose);
    if (ep == t.ego_poses.end())
      throw FileError((t.dir / "ego_pose.json").string(),
                      "ego pose " + kf->second.ego_pose + " of sample_data " + kf->second.token + " is missing");
    NuscenesLidarFrame f;
    f.sample_data_token = kf->second.token;
    f.sample_token = s;
    f.filename = kf->second.filename;
    f.path = (fs::path(t.root) / f.filename).string();
    f.timestamp_us = kf->second.timestamp;
    f.T_global_ego = ep->second;
    f.T_ego_lidar = t.calibrations.at(kf->second.calibrated);
    frames.push_back(std::move(f));
    s = it->second.next;
  }
  return frames;
}

}  // namespace

NuscenesDataset load_nuscenes(const std::string& root, const std::string& version, const std::string& channel) {
  const fs::path dir = fs::path(root) / version;
  if (!fs::is_directory(dir))
    throw FileError(dir.string(), "no such folder (expected the nuScenes tables of " + version + ")");
  Tables t;
  t.dir = dir;
  t.root = root;
  t.channel = channel;
  t.calibrations = channel_calibrations(dir, channel);
  t.key_by_sample = key_frames_by_sample(dir, t.calibrations, channel);
  t.ego_poses = key_frame_poses(dir, t.key_by_sample);
  read_table(dir, "sample", [&](const json& rec, std::size_t i, const std::string& path) {
    t.samples[str(rec, "token", i, path)] = {str(rec, "next", i, path), str(rec, "scene_token", i, path)};
    return false;
  });

  NuscenesDataset ds;
  ds.root = root;
  ds.version = version;
  const std::string scene_path = (dir / "scene.json").string();
  const json scenes = read_table(dir, "scene", [](const json&, std::size_t, const std::string&) { return true; });
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const json& rec = scenes[i];
    NuscenesScene sc;
    sc.token = str(rec, "token", i, scene_path);
    sc.name = str(rec, "name", i, scene_path);
    sc.key_frames = scene_key_frames(t, sc.token, sc.name, str(rec, "first_sample_token", i, scene_path));
    ds.scenes.push_back(std::move(sc));
  }
  return ds;
}

Transform nuscenes_relative_pose(const NuscenesLidarFrame& source, const NuscenesLidarFrame& target) {
  return target.T_global_lidar().inverse() * source.T_global_lidar();
}

std::vector<ScanPair> nuscenes_pairs(const NuscenesDataset& ds, int gap, bool check_files) {
  if (gap <= 0) throw Error("pair gap must be positive, got " + std::to_string(gap));
  std::vector<ScanPair> pairs;
  for (const auto& sc : ds.scenes) {
    for (std::size_t k = 0; k + static_cast<std::size_t>(gap) < sc.key_frames.size(); ++k) {
      const auto& s = sc.key_frames[k];
      const auto& t = sc.key_frames[k + static_cast<std::size_t>(gap)];
      for (const auto* f : {&s, &t})
        if (check_files && !fs::exists(f->path))
          throw FileError(f->path, "missing scan of sample_data " + f->sample_data_token + " (scene " + sc.name + ")");
      pairs.push_back({sc.name + "/" + std::to_string(k) + "-" + std::to_string(k + static_cast<std::size_t>(gap)),
                       s.path, t.path, nuscenes_relative_pose(s, t)});
    }
  }
  return pairs;
}

std::vector<ScanPair> nuscenes_pairs_from_list(const std::string& root, const std::string& list_path) {
  const auto entries = io::read_pair_list(list_path);
  const auto lines = pair_list_lines(list_path);
  const std::string stem = fs::path(list_path).stem().string();
  std::vector<ScanPair> pairs;
  pairs.reserve(entries.size());
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const auto& e = entries[k];
    const int line = k < lines.size() ? lines[k] : static_cast<int>(k + 1);
    ScanPair p{stem + "/" + std::to_string(line), (fs::path(root) / e.source).string(),
               (fs::path(root) / e.target).string(), e.T_target_source};
    for (const auto* path : {&p.source_path, &p.target_path})
      if (!fs::exists(*path)) throw FileError(list_path, "names a scan that is missing: " + *path, line);
    pairs.push_back(std::move(p));
  }
  return pairs;
}

}  // namespace hdmnet
