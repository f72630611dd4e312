// The KITTI reader's ground truth against an independent computation from the real files, and every bad input
// named with its file and line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "hdmnet/core/error.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

namespace {

// Independent of the library's parsers: whitespace-separated numbers after an optional "KEY:".
std::vector<Eigen::Matrix4d> parse_matrices(const std::string& path, const std::string& key = "") {
  std::ifstream in(path);
  std::vector<Eigen::Matrix4d> out;
  std::string line;
  while (std::getline(in, line)) {
    if (!key.empty()) {
      if (line.rfind(key + ":", 0) != 0) continue;
      line = line.substr(key.size() + 1);
    }
    std::istringstream ss(line);
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) ss >> M(r, c);
    if (ss) out.push_back(M);
  }
  return out;
}

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  hdmnet::test::write_bytes(p.string(), text);
}

// A tiny valid KITTI-layout sequence with `frames` identity-ish poses.
void make_sequence(const fs::path& root, int frames) {
  std::string poses;
  for (int f = 0; f < frames; ++f) poses += "1 0 0 0 0 1 0 0 0 0 1 " + std::to_string(0.5 * f) + "\n";
  write(root / "poses/00.txt", poses);
  write(root / "sequences/00/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nTr: 0 -1 0 0 0 0 -1 0 1 0 0 -0.3\n");
  for (int f = 0; f < frames; ++f)
    write(root / "sequences/00/velodyne" / (io::frame_name(f) + ".bin"), std::string(32, '\0'));
}

template <typename F>
std::string error_of(F&& f) {
  return hdmnet::test::error_message(std::forward<F>(f));
}

}  // namespace

TEST(KittiInput, ReaderGroundTruthMatchesHandComputedTransformsOfTheRealData) {
  HDMNET_REQUIRE_SHARED(shared);
  const std::string root = shared + "/data/kitti00";
  const auto P = parse_matrices(root + "/poses/00.txt");
  const auto Tr = parse_matrices(root + "/sequences/00/calib.txt", "Tr");
  ASSERT_EQ(P.size(), 11u);
  ASSERT_EQ(Tr.size(), 1u);
  // Every pair (i, i + gap): T = Tr^-1 P_dst^-1 P_src Tr by hand, in plain Eigen.
  for (int gap : {1, 3, 10}) {
    const auto pairs = kitti_pairs_from_poses(root, {0}, gap);
    ASSERT_EQ(pairs.size(), static_cast<std::size_t>(11 - gap));
    for (int i = 0; i + gap <= 10; ++i) {
      const Eigen::Matrix4d expected = Tr[0].inverse() * P[i + gap].inverse() * P[i] * Tr[0];
      EXPECT_LT((pairs[i].T_target_source.matrix() - expected).cwiseAbs().maxCoeff(), 2e-6)
          << "pair " << i << " gap " << gap;
    }
  }
  // And the shipped list of official ground truth (computed the same way, 9 decimals).
  const auto official = io::read_pair_list(root + "/pairs_official/00.txt");
  const KittiSequence seq = load_kitti_sequence(root, 0);
  ASSERT_EQ(official.size(), 10u);
  for (const auto& e : official) {
    const int s = std::stoi(e.source), t = std::stoi(e.target);
    const Transform T = io::kitti_relative_pose(seq.T_world_cam0[s], seq.T_world_cam0[t], seq.T_cam0_velo);
    // The list has 9 decimals and the poses 7 significant digits.
    EXPECT_LT((T.matrix() - e.T_target_source.matrix()).cwiseAbs().maxCoeff(), 5e-6) << e.source << " -> " << e.target;
  }
  // The dataset interface gives the same pairs.
  DatasetSpec spec;
  spec.root = root;
  spec.sequences = {0};
  spec.gap = 10;
  EXPECT_EQ(load_scan_pairs(spec).size(), 1u);
  spec.pair_lists = root + "/pairs_refined";
  EXPECT_EQ(load_scan_pairs(spec).size(), 10u);
}

TEST(KittiInput, VariedSpacingListsEveryPairAtEachSpacingOnce) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 6);  // frames 0-5, 0.5 m apart along z of the camera
  DatasetSpec spec;
  spec.root = dir.path().string();
  spec.sequences = {0};
  spec.gap = 3;
  spec.min_gap = 1;
  const auto pairs = load_scan_pairs(spec);
  // Counted by hand: spacing 1 gives 5 pairs, 2 gives 4, 3 gives 3.
  ASSERT_EQ(pairs.size(), 12u);
  std::set<std::string> ids;
  for (const auto& p : pairs) {
    ids.insert(p.id);
    const int i = std::stoi(p.id.substr(3, 6)), j = std::stoi(p.id.substr(10, 6));
    EXPECT_GE(j - i, 1) << p.id;
    EXPECT_LE(j - i, 3) << p.id;
    // The poses move 0.5 m per frame: the target is (j - i) / 2 m from the source.
    EXPECT_NEAR(p.T_target_source.translation().norm(), 0.5 * (j - i), 1e-9) << p.id;
  }
  EXPECT_EQ(ids.size(), pairs.size());
  spec.min_gap = 0;
  EXPECT_EQ(load_scan_pairs(spec).size(), 3u);
  spec.min_gap = 3;  // not below the spacing
  EXPECT_NE(error_of([&] { load_scan_pairs(spec); }).find("smallest spacing (3) must be in 1..2"), std::string::npos);
  spec.min_gap = 1;
  spec.pair_lists = dir.path().string() + "/lists";
  EXPECT_NE(error_of([&] { load_scan_pairs(spec); }).find("varied spacing needs pairs from the poses"),
            std::string::npos);
}

TEST(KittiInput, AShareOfPairsAtTheLongestSpacingListsThemAgain) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 6);  // frames 0-5
  DatasetSpec spec;
  spec.root = dir.path().string();
  spec.sequences = {0};
  spec.gap = 3;
  spec.min_gap = 1;
  spec.gap_share = 0.75;  // spacings 1 and 2 give 5 + 4 = 9 pairs; spacing 3 gives 3
  EXPECT_NEAR(longest_spacing_share(spec), 0.75, 1e-12);
  const auto pairs = load_scan_pairs(spec);
  // By hand: copies = 0.75 / 0.25 * 9 / 3 = 9, so 9 + 9 * 3 = 36 pairs, 27 of them (75%) 3 frames apart.
  ASSERT_EQ(pairs.size(), 36u);
  std::set<std::string> ids;
  int longest = 0;
  for (const auto& p : pairs) {
    ids.insert(p.id);
    if (std::abs(p.T_target_source.translation().norm() - 1.5) < 1e-9) ++longest;
  }
  EXPECT_EQ(longest, 27);
  EXPECT_EQ(ids.size(), pairs.size());  // copies 2 to 9 of a pair: its id, '#' and the number
  EXPECT_EQ(ids.count("00/000000-000003#9"), 1u);
  spec.gap_share = 0;
  EXPECT_NEAR(longest_spacing_share(spec), 1.0 / 3, 1e-12);
  EXPECT_EQ(load_scan_pairs(spec).size(), 12u);
  spec.min_gap = 0;
  EXPECT_EQ(longest_spacing_share(spec), 1.0);
  spec.gap_share = 0.5;  // a share needs varied spacing
  EXPECT_NE(error_of([&] { load_scan_pairs(spec); }).find("needs varied spacing"), std::string::npos);
  spec.min_gap = 1;
  spec.gap_share = 1;
  EXPECT_NE(error_of([&] { load_scan_pairs(spec); }).find("must be in [0, 1)"), std::string::npos);
}

TEST(KittiInput, MissingPosesOrCalibNameTheFile) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 3);
  fs::remove(dir.path() / "poses/00.txt");
  std::string e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("poses/00.txt"), std::string::npos) << e;
  make_sequence(dir.path(), 3);
  fs::remove(dir.path() / "sequences/00/calib.txt");
  e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("calib.txt"), std::string::npos) << e;
  write(dir.path() / "sequences/00/calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("Tr"), std::string::npos) << e;
}

TEST(KittiInput, MalformedPoseLineNamesFileAndLine) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 3);
  write(dir.path() / "poses/00.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n1 0 0 0 0 1 0 0 0 0 1 0\n");
  const std::string e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("00.txt:2"), std::string::npos) << e;
}

TEST(KittiInput, GapsInFrameNumbersAndSurplusScansAreErrors) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 6);
  fs::remove(dir.path() / "sequences/00/velodyne/000002.bin");
  std::string e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("000002.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("gap"), std::string::npos) << e;
  EXPECT_NE(e.find("000003.bin"), std::string::npos) << e;

  make_sequence(dir.path(), 6);
  write(dir.path() / "sequences/00/velodyne/000009.bin", std::string(16, '\0'));
  e = error_of([&] { load_kitti_sequence(dir.path().string(), 0); });
  EXPECT_NE(e.find("000009.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("without a pose"), std::string::npos) << e;
  fs::remove(dir.path() / "sequences/00/velodyne/000009.bin");
  EXPECT_EQ(load_kitti_sequence(dir.path().string(), 0).num_frames(), 6u);
}

TEST(KittiInput, PairListsNamingMissingFramesOrMalformedGiveTheLine) {
  hdmnet::test::TempDir dir;
  make_sequence(dir.path(), 4);
  // Blank lines count: the missing frame is on line 3 of the file.
  write(dir.path() / "lists/00.txt",
        "000000 000001 1 0 0 0 0 1 0 0 0 0 1 0\n\n000001 000008 1 0 0 0 0 1 0 0 0 0 1 0\n");
  std::string e = error_of([&] { kitti_pairs_from_lists(dir.path().string(), (dir.path() / "lists").string(), {0}); });
  EXPECT_NE(e.find("00.txt:3"), std::string::npos) << e;
  EXPECT_NE(e.find("000008.bin"), std::string::npos) << e;
  write(dir.path() / "lists/00.txt", "000000 000001 1 0 0 0 0 1 0 0 0 0 1 0\n000001 000002 1 0 0 0 0 1 0 0 0 0 1\n");
  e = error_of([&] { kitti_pairs_from_lists(dir.path().string(), (dir.path() / "lists").string(), {0}); });
  EXPECT_NE(e.find("00.txt:2"), std::string::npos) << e;
  write(dir.path() / "lists/00.txt", "000000 000001 1 0 0 0 0 1 0 0 0 0 1 zero\n");
  e = error_of([&] { kitti_pairs_from_lists(dir.path().string(), (dir.path() / "lists").string(), {0}); });
  EXPECT_NE(e.find("00.txt:1"), std::string::npos) << e;
  EXPECT_NE(e.find("zero"), std::string::npos) << e;
  e = error_of([&] { kitti_pairs_from_lists(dir.path().string(), (dir.path() / "nowhere").string(), {0}); });
  EXPECT_NE(e.find("nowhere"), std::string::npos) << e;
}
