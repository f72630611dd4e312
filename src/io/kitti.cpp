#include "hdmnet/io/kitti.h"

#include <cstdio>
#include <sstream>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "text_util.h"

namespace hdmnet::io {

using detail::parse_double;
using detail::split_ws;

namespace {

// Builds a rigid transform from 12 parsed numbers, rejecting rotations that are not orthonormal (the files hold
// 9-12 decimals, so 1e-4 is generous yet catches swapped or garbled columns).
Transform rigid_from_12(const std::array<double, 12>& v, const std::string& path, int line) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topRows<3>() << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11];
  try {
    return geometry::orthonormalized(geometry::transform_from_matrix(M, "transform", 1e-4));
  } catch (const Error& e) {
    throw FileError(path, e.what(), line);
  }
}

std::array<double, 12> parse_12(const std::vector<std::string>& tokens, std::size_t first, const std::string& path,
                                int line) {
  std::array<double, 12> v{};
  for (std::size_t k = 0; k < 12; ++k) v[k] = parse_double(tokens[first + k], path, line);
  return v;
}

void append_12(std::string& out, const Transform& T, const char* fmt) {
  const auto v = geometry::transform_to_3x4(T);
  char buf[64];
  for (std::size_t k = 0; k < 12; ++k) {
    std::snprintf(buf, sizeof buf, fmt, v[k]);
    if (k) out += ' ';
    out += buf;
  }
}

bool blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }

// Calls row(tokens, line number) for every non-blank line of the text file `path`, split on white space.
template <typename Row>
void for_each_row(const std::string& path, Row&& row) {
  auto in = detail::open_text(path);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!blank(line)) row(split_ws(line), n);
  }
}

}  // namespace

std::vector<Transform> read_kitti_poses(const std::string& path) {
  std::vector<Transform> poses;
  for_each_row(path, [&](const std::vector<std::string>& tokens, int n) {
    if (tokens.size() != 12)
      throw FileError(path, "a pose line needs 12 numbers (3x4 row-major), got " + std::to_string(tokens.size()), n);
    poses.push_back(rigid_from_12(parse_12(tokens, 0, path, n), path, n));
  });
  if (poses.empty()) throw FileError(path, "contains no poses");
  return poses;
}

void write_kitti_poses(const std::string& path, const std::vector<Transform>& poses) {
  std::string out;
  for (const auto& T : poses) {
    append_12(out, T, "%.12e");
    out += '\n';
  }
  write_file_atomically(path, out);
}

KittiCalib read_kitti_calib(const std::string& path) {
  auto in = detail::open_text(path);
  KittiCalib calib;
  std::string line;
  int n = 0, tr_line = 0;
  while (std::getline(in, line)) {
    ++n;
    if (blank(line)) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos || colon == 0)
      throw FileError(path, "expected 'KEY: numbers', got '" + line.substr(0, 40) + "'", n);
    const std::string key = line.substr(0, colon);
    std::vector<double> values;
    for (const auto& tok : split_ws(line.substr(colon + 1))) values.push_back(parse_double(tok, path, n));
    if (key == "Tr") tr_line = n;
    calib.entries[key] = std::move(values);
  }
  const auto it = calib.entries.find("Tr");
  if (it == calib.entries.end()) throw FileError(path, "no 'Tr:' line (velodyne -> cam0 transform)");
  if (it->second.size() != 12)
    throw FileError(path, "Tr needs 12 numbers (3x4 row-major), got " + std::to_string(it->second.size()), tr_line);
  std::array<double, 12> v{};
  std::copy(it->second.begin(), it->second.end(), v.begin());
  calib.T_cam0_velo = rigid_from_12(v, path, tr_line);
  return calib;
}

void write_kitti_calib(const std::string& path, const KittiCalib& calib) {
  std::string out;
  char buf[64];
  auto entries = calib.entries;
  const auto tr = geometry::transform_to_3x4(calib.T_cam0_velo);
  entries["Tr"] = std::vector<double>(tr.begin(), tr.end());
  for (const auto& [key, values] : entries) {
    out += key + ":";
    for (double v : values) {
      std::snprintf(buf, sizeof buf, " %.12e", v);
      out += buf;
    }
    out += '\n';
  }
  write_file_atomically(path, out);
}

Transform kitti_relative_pose(const Transform& T_world_cam0_src, const Transform& T_world_cam0_dst,
                              const Transform& T_cam0_velo) {
  // T_velo(i) = Tr^-1 P_i Tr is the pose of scan i in the velodyne frame of scan 0 (docs/reference/data_formats.md
  // "Datasets").
  const Transform Tr_inv = T_cam0_velo.inverse();
  const Transform T_src = Tr_inv * T_world_cam0_src * T_cam0_velo;
  const Transform T_dst = Tr_inv * T_world_cam0_dst * T_cam0_velo;
  return T_dst.inverse() * T_src;
}

std::vector<PairEntry> read_pair_list(const std::string& path) {
  std::vector<PairEntry> pairs;
  for_each_row(path, [&](const std::vector<std::string>& tokens, int n) {
    if (tokens.size() != 14)
      throw FileError(
          path,
          "a pair line needs 14 fields (src dst and a 3x4 row-major transform), got " + std::to_string(tokens.size()),
          n);
    pairs.push_back({tokens[0], tokens[1], rigid_from_12(parse_12(tokens, 2, path, n), path, n)});
  });
  return pairs;
}

void write_pair_list(const std::string& path, const std::vector<PairEntry>& pairs) {
  std::string out;
  for (const auto& p : pairs) {
    out += p.source + ' ' + p.target + ' ';
    append_12(out, p.T_target_source, "%.9f");
    out += '\n';
  }
  write_file_atomically(path, out);
}

std::vector<int> parse_sequence_list(const std::string& text) {
  auto bad = [&](const std::string& why) {
    return Error("sequence list '" + text + "': " + why + " (expected e.g. 00-10 or 08,09,10)");
  };
  auto parse_int = [&](const std::string& s) {
    if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789") != std::string::npos)
      throw bad("'" + s + "' is not a sequence number");
    return std::stoi(s);
  };
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto dash = item.find('-');
    if (dash == std::string::npos) {
      out.push_back(parse_int(item));
    } else {
      const int a = parse_int(item.substr(0, dash)), b = parse_int(item.substr(dash + 1));
      if (b < a) throw bad("range " + item + " runs backwards");
      for (int s = a; s <= b; ++s) out.push_back(s);
    }
  }
  if (out.empty()) throw bad("no sequences");
  return out;
}

std::string sequence_name(int sequence) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%02d", sequence);
  return buf;
}

std::string frame_name(int frame) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d", frame);
  return buf;
}

}  // namespace hdmnet::io
