#include "hdmnet/sim/sensor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

nlohmann::json sensor_record(const SensorModel& s) {
  return {{"name", s.name},
          {"axes", s.axes_name()},
          {"beams", s.num_beams()},
          {"azimuth_columns", s.azimuth_columns},
          {"rotation_hz", s.rotation_hz},
          {"max_range_m", s.max_range_m},
          {"elevations_deg", s.elevations_deg}};
}

std::string SensorModel::axes_name() const {
  const Eigen::Matrix3d R = T_ego_sensor.linear();
  // Within 10 deg: a mounting's small tilt (nuScenes' LIDAR_TOP leans by about 1 deg) keeps its axes.
  const double c = std::cos(10.0 * M_PI / 180.0);
  const bool z_up = R.col(2).z() > c;
  if (z_up && R.col(0).x() > c) return "kitti";
  if (z_up && -R.col(0).y() > c) return "nuscenes";
  return "other";
}

void SensorModel::validate() const {
  if (elevations_deg.empty()) throw Error("sensor '" + name + "': no beams");
  if (beam_height_offsets_m.size() != elevations_deg.size())
    throw Error("sensor '" + name + "': " + std::to_string(beam_height_offsets_m.size()) + " beam offsets for " +
                std::to_string(elevations_deg.size()) + " beams");
  for (double e : elevations_deg)
    if (!(e > -90.0 && e < 90.0)) throw Error("sensor '" + name + "': beam elevation " + std::to_string(e) + " deg");
  if (azimuth_columns < 8) throw Error("sensor '" + name + "': azimuth_columns must be >= 8");
  if (!(rotation_hz > 0.0)) throw Error("sensor '" + name + "': rotation_hz must be positive");
  if (!(min_range_m >= 0.0 && max_range_m > min_range_m))
    throw Error("sensor '" + name + "': need 0 <= min_range_m < max_range_m");
}

namespace {

using json = nlohmann::json;

// The profiles of sensors/*.json, built in: {"name", "json text"} pairs (src/sim/CMakeLists.txt generates them).
const std::vector<std::pair<std::string, std::string>>& builtin_profiles() {
  static const std::vector<std::pair<std::string, std::string>> profiles = {
#include "hdmnet/sim/sensor_profiles.inc"
  };
  return profiles;
}

void check_keys(const json& j, std::initializer_list<const char*> known, const std::string& what, const char* where) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(known.begin(), known.end(), [&](const char* k) { return it.key() == k; }) == known.end())
      throw FileError(what, std::string("unknown field '") + it.key() + "' in " + where);
}

Eigen::Vector3d vector3(const json& j, const std::string& what, const char* field) {
  if (!j.is_array() || j.size() != 3) throw FileError(what, std::string(field) + " must be 3 numbers");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

void read_beams(const json& b, SensorModel& s, const std::string& what) {
  check_keys(b, {"elevations_deg", "uniform", "height_offsets_m"}, what, "beams");
  if (b.contains("elevations_deg") == b.contains("uniform"))
    throw FileError(what, "beams needs elevations_deg or uniform (one of the two)");
  if (b.contains("elevations_deg")) {
    s.elevations_deg = b.at("elevations_deg").get<std::vector<double>>();
    for (std::size_t i = 1; i < s.elevations_deg.size(); ++i)
      if (!(s.elevations_deg[i] <= s.elevations_deg[i - 1]))
        throw FileError(what, "beams.elevations_deg must run from the highest beam down");
  } else {
    const json& u = b.at("uniform");
    check_keys(u, {"top_deg", "bottom_deg", "count"}, what, "beams.uniform");
    const double top = u.at("top_deg").get<double>(), bottom = u.at("bottom_deg").get<double>();
    const int count = u.at("count").get<int>();
    if (count < 2 || !(top > bottom)) throw FileError(what, "beams.uniform needs count >= 2 and top_deg > bottom_deg");
    for (int i = 0; i < count; ++i) s.elevations_deg.push_back(top + (bottom - top) * i / (count - 1.0));
  }
  const auto offsets = b.value("height_offsets_m", std::vector<double>{0.0});
  if (offsets.size() == 1)
    s.beam_height_offsets_m.assign(s.elevations_deg.size(), offsets.front());
  else
    s.beam_height_offsets_m = offsets;  // one per beam (validate() checks the count)
}

}  // namespace

SensorModel parse_sensor_profile(const std::string& json_text, const std::string& what) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::exception& e) {
    throw FileError(what, std::string("not valid JSON: ") + e.what());
  }
  SensorModel s;
  try {
    check_keys(j,
               {"name", "description", "source", "beams", "azimuth_columns", "rotation_hz", "rotation", "deskewed",
                "range_m", "mounting", "ego_body"},
               what, "the profile");
    s.name = j.at("name").get<std::string>();
    s.source = j.value("source", std::string());
    read_beams(j.at("beams"), s, what);
    s.azimuth_columns = j.at("azimuth_columns").get<int>();
    s.rotation_hz = j.at("rotation_hz").get<double>();
    const std::string rotation = j.value("rotation", std::string("counter-clockwise"));
    if (rotation != "counter-clockwise" && rotation != "clockwise")
      throw FileError(what, "rotation must be counter-clockwise or clockwise, got '" + rotation + "'");
    s.counter_clockwise = rotation == "counter-clockwise";
    s.deskewed = j.value("deskewed", false);
    const json& r = j.at("range_m");
    check_keys(r, {"min", "max"}, what, "range_m");
    s.min_range_m = r.at("min").get<double>();
    s.max_range_m = r.at("max").get<double>();
    const json& m = j.at("mounting");
    check_keys(m, {"translation_m", "rotation_wxyz"}, what, "mounting");
    const json& q = m.at("rotation_wxyz");
    if (!q.is_array() || q.size() != 4) throw FileError(what, "mounting.rotation_wxyz must be 4 numbers");
    const Eigen::Quaterniond quat(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
    if (!(quat.norm() > 0.5)) throw FileError(what, "mounting.rotation_wxyz is not a rotation (norm near 0)");
    s.T_ego_sensor = Transform::Identity();
    s.T_ego_sensor.linear() = quat.normalized().toRotationMatrix();
    s.T_ego_sensor.translation() = vector3(m.at("translation_m"), what, "mounting.translation_m");
    for (const json& box : j.value("ego_body", json::array())) {
      check_keys(box, {"min_m", "max_m"}, what, "ego_body");
      s.ego_body.push_back(
          {vector3(box.at("min_m"), what, "ego_body.min_m"), vector3(box.at("max_m"), what, "ego_body.max_m")});
    }
  } catch (const json::exception& e) {  // a missing field or one of the wrong type
    throw FileError(what, std::string("not a sensor profile: ") + e.what());
  }
  try {
    s.validate();
  } catch (const Error& e) {
    throw FileError(what, e.what());
  }
  return s;
}

SensorModel read_sensor_profile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open the sensor profile");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_sensor_profile(text.str(), path);
}

std::vector<std::string> builtin_sensor_names() {
  std::vector<std::string> names;
  for (const auto& [name, text] : builtin_profiles()) names.push_back(name);
  return names;
}

SensorModel sensor_by_name(const std::string& name_or_path) {
  const bool is_path = name_or_path.find('/') != std::string::npos ||
                       (name_or_path.size() > 5 && name_or_path.compare(name_or_path.size() - 5, 5, ".json") == 0);
  if (is_path) return read_sensor_profile(name_or_path);
  for (const auto& [name, text] : builtin_profiles())
    if (name == name_or_path) return parse_sensor_profile(text, "built-in sensor profile " + name + ".json");
  std::string known;
  for (const auto& n : builtin_sensor_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown sensor '" + name_or_path + "' (built in: " + known + "; or a profile file, NAME.json)");
}

SensorModel hdl64e_kitti() { return sensor_by_name("hdl64e"); }

SensorModel hdl32e_nuscenes() { return sensor_by_name("hdl32e"); }

}  // namespace hdmnet::sim
