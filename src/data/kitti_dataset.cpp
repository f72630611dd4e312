#include "hdmnet/data/kitti_dataset.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "hdmnet/core/error.h"
#include "hdmnet/io/kitti.h"

namespace hdmnet {

namespace fs = std::filesystem;

std::vector<int> kitti_split(const std::string& split) {
  if (split == "train") return {0, 1, 2, 3, 4, 5};
  if (split == "val") return {6, 7};
  if (split == "test") return {8, 9, 10};
  throw Error("unknown KITTI split '" + split + "' (expected train, val or test)");
}

std::string KittiSequence::scan_path(int frame) const {
  return (fs::path(velodyne_dir) / (io::frame_name(frame) + ".bin")).string();
}

Transform KittiSequence::T_velo0_velo(int frame) const {
  return T_cam0_velo.inverse() * T_world_cam0.at(static_cast<std::size_t>(frame)) * T_cam0_velo;
}

KittiSequence load_kitti_sequence(const std::string& root, int sequence) {
  const fs::path seq_dir = fs::path(root) / "sequences" / io::sequence_name(sequence);
  const std::string poses_path = (fs::path(root) / "poses" / (io::sequence_name(sequence) + ".txt")).string();
  if (!fs::is_directory(seq_dir)) throw FileError(seq_dir.string(), "no such sequence folder");
  KittiSequence s;
  s.sequence = sequence;
  s.velodyne_dir = (seq_dir / "velodyne").string();
  s.T_world_cam0 = io::read_kitti_poses(poses_path);
  s.T_cam0_velo = io::read_kitti_calib((seq_dir / "calib.txt").string()).T_cam0_velo;
  // The frame numbers present in velodyne/: a gap (or surplus scans) means scans and poses do not match.
  std::vector<bool> present(s.num_frames(), false);
  int surplus = -1;
  std::error_code ec;
  if (fs::is_directory(s.velodyne_dir, ec))
    for (const auto& e : fs::directory_iterator(s.velodyne_dir, ec)) {
      const std::string stem = e.path().stem().string();
      if (e.path().extension() != ".bin" || stem.size() != 6 ||
          stem.find_first_not_of("0123456789") != std::string::npos)
        continue;
      const int f = std::stoi(stem);
      if (static_cast<std::size_t>(f) < present.size())
        present[static_cast<std::size_t>(f)] = true;
      else
        surplus = std::max(surplus, f);
    }
  for (std::size_t f = 0; f < s.num_frames(); ++f) {
    if (present[f] || fs::exists(s.scan_path(static_cast<int>(f)))) continue;
    std::size_t later = f + 1;
    while (later < present.size() && !present[later]) ++later;
    std::string why = "missing scan: " + poses_path + " has " + std::to_string(s.num_frames()) + " poses";
    if (later < present.size())
      why += "; the frame numbers have a gap (" + io::frame_name(static_cast<int>(f)) + ".bin missing, " +
             io::frame_name(static_cast<int>(later)) + ".bin present)";
    throw FileError(s.scan_path(static_cast<int>(f)), why);
  }
  if (surplus >= 0)
    throw FileError(s.scan_path(surplus), "scan without a pose: " + poses_path + " has only " +
                                              std::to_string(s.num_frames()) + " poses (frames 0-" +
                                              std::to_string(s.num_frames() - 1) + ")");
  return s;
}

std::vector<ScanPair> kitti_pairs_from_poses(const std::string& root, const std::vector<int>& sequences, int gap) {
  if (gap <= 0) throw Error("pair gap must be positive, got " + std::to_string(gap));
  std::vector<ScanPair> pairs;
  for (int seq : sequences) {
    const KittiSequence s = load_kitti_sequence(root, seq);
    for (int i = 0; i + gap < static_cast<int>(s.num_frames()); ++i) {
      const int j = i + gap;
      pairs.push_back({io::sequence_name(seq) + "/" + io::frame_name(i) + "-" + io::frame_name(j), s.scan_path(i),
                       s.scan_path(j),
                       io::kitti_relative_pose(s.T_world_cam0[static_cast<std::size_t>(i)],
                                               s.T_world_cam0[static_cast<std::size_t>(j)], s.T_cam0_velo)});
    }
  }
  return pairs;
}

std::vector<int> pair_list_lines(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, fs::exists(path) ? "cannot open" : "no such file");
  std::vector<int> lines;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(n);
  }
  return lines;
}

std::vector<ScanPair> kitti_pairs_from_lists(const std::string& root, const std::string& pairs_dir,
                                             const std::vector<int>& sequences) {
  std::vector<ScanPair> pairs;
  for (int seq : sequences) {
    const std::string list = (fs::path(pairs_dir) / (io::sequence_name(seq) + ".txt")).string();
    const fs::path velo = fs::path(root) / "sequences" / io::sequence_name(seq) / "velodyne";
    const auto entries = io::read_pair_list(list);
    const auto lines = pair_list_lines(list);
    for (std::size_t k = 0; k < entries.size(); ++k) {
      const auto& e = entries[k];
      const int line = k < lines.size() ? lines[k] : static_cast<int>(k + 1);
      ScanPair p{io::sequence_name(seq) + "/" + e.source + "-" + e.target, (velo / (e.source + ".bin")).string(),
                 (velo / (e.target + ".bin")).string(), e.T_target_source};
      for (const auto* path : {&p.source_path, &p.target_path})
        if (!fs::exists(*path)) throw FileError(list, "names a frame whose scan is missing: " + *path, line);
      pairs.push_back(std::move(p));
    }
  }
  return pairs;
}

}  // namespace hdmnet
