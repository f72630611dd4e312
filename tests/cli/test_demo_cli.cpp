// hdmnet demo and hdmnet visualize as a user runs them: tables, pictures, ground truth, and bad input.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace fs = std::filesystem;
using hdmnet::test::CliRun;
using hdmnet::test::contains;
using hdmnet::test::read_bytes;
using hdmnet::test::TempDir;
using hdmnet::test::write_bytes;

namespace {
CliRun run(const std::string& args) { return hdmnet::test::run_command(HDMNET_CLI, args); }

bool trained_model_installed() {
  return std::getenv("HDMNET_MODEL") || fs::exists(fs::path(HDMNET_SOURCE_DIR) / "models/hdmnet_kitti.pt");
}

// Width and height from a PNG's IHDR chunk, after its signature; {0, 0} when the file is not a PNG.
std::pair<uint32_t, uint32_t> png_size(const std::string& path) {
  const std::string b = read_bytes(path);
  if (b.size() < 24 || b.substr(0, 8) != std::string("\x89PNG\r\n\x1a\n", 8) || b.substr(12, 4) != "IHDR")
    return {0, 0};
  auto be32 = [&](std::size_t o) {
    return (uint32_t(uint8_t(b[o])) << 24) | (uint32_t(uint8_t(b[o + 1])) << 16) | (uint32_t(uint8_t(b[o + 2])) << 8) |
           uint32_t(uint8_t(b[o + 3]));
  };
  return {be32(16), be32(20)};
}

// The cells of the table row whose method is `label` (trimmed), or nothing.
std::vector<std::string> table_row(const std::string& output, const std::string& label) {
  const std::size_t at = output.find("| " + label + " ");
  if (at == std::string::npos) return {};
  std::stringstream line(output.substr(at + 1, output.find('\n', at) - at - 1));
  std::vector<std::string> cells;
  std::string cell;
  while (std::getline(line, cell, '|')) {
    const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return cells;
}

// A room (floor and three walls, 16000 points) as a KITTI .bin, and the same room 0.6 m further along x: every
// translation is constrained, so ICP from the identity recovers the 0.6 m.
void write_room_pair(const TempDir& dir) {
  std::string a, b;
  auto add = [&](float x, float y, float z) {
    for (float c : {x, y, z, 0.5f}) hdmnet::test::append_le(a, c);
    for (float c : {x - 0.6f, y, z, 0.5f}) hdmnet::test::append_le(b, c);
  };
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 50; ++j) {
      const float u = -12.f + 0.25f * static_cast<float>(i), v = 0.1f * static_cast<float>(j);
      add(u, -6.f, v - 1.7f);
      add(u, 6.f, v - 1.7f);
      add(8.f, -6.f + 0.24f * static_cast<float>(j), -1.7f + 0.06f * static_cast<float>(i));
      add(u, -6.f + 0.24f * static_cast<float>(j), -1.7f);
    }
  write_bytes(dir.file("a.bin"), a);
  write_bytes(dir.file("b.bin"), b);
  // T_target_source: b = a - (0.6, 0, 0); KITTI pair-list layout (3x4 row-major).
  write_bytes(dir.file("gt.txt"), "1 0 0 -0.6 0 1 0 0 0 0 1 0\n");
}
}  // namespace

TEST(DemoCli, SimulatesAPairRegistersItAndWritesThePictures) {
  TempDir dir;
  const std::string out = dir.file("demo out");  // a space in the path
  // 0.5 m apart: point-to-plane ICP from the identity converges to centimetres there, an estimate independent of
  // the simulator's poses that the demo's ground truth must agree with.
  const CliRun r = run("demo --out '" + out + "' --methods icp_p2pl --distance 0.5 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "pair: simulated urban scene (seed 3)")) << r.output;
  EXPECT_TRUE(contains(r.output, "| method ")) << r.output;
  EXPECT_TRUE(contains(r.output, "RTE (m)")) << r.output;
  EXPECT_TRUE(contains(r.output, "| HDMNet")) << r.output;
  const std::vector<std::string> icp = table_row(r.output, "ICP (point-to-plane)");
  ASSERT_EQ(icp.size(), 5u) << r.output;
  EXPECT_LT(std::stod(icp[1]), 0.1) << r.output;  // RTE (m)
  EXPECT_LT(std::stod(icp[2]), 0.2) << r.output;  // RRE (deg)
  EXPECT_EQ(icp[3], "yes");
  if (!trained_model_installed()) {
    EXPECT_TRUE(contains(r.output, "RANDOM WEIGHTS")) << r.output;
  }

  const std::pair<uint32_t, uint32_t> reg_size{1000, 1000}, kp_size{1800, 1200};
  EXPECT_EQ(png_size(out + "/registration.png"), reg_size);
  EXPECT_EQ(png_size(out + "/keypoints.png"), kp_size);
  EXPECT_EQ(png_size(out + "/icp_p2pl.png"), reg_size);
  for (const char* f : {"registration.png", "keypoints.png", "icp_p2pl.png", "table.md"})
    EXPECT_TRUE(contains(r.output, out + "/" + f)) << f << "\n" << r.output;
  EXPECT_TRUE(contains(read_bytes(out + "/table.md"), "| ICP (point-to-plane)"));
  EXPECT_TRUE(contains(r.output, "output folder: " + out)) << r.output;
}

TEST(DemoCli, RunsOnTheUsersScansWithTheirGroundTruth) {
  TempDir dir;
  write_room_pair(dir);
  const CliRun r = run("demo --source " + dir.file("a.bin") + " --target " + dir.file("b.bin") + " --gt " +
                       dir.file("gt.txt") + " --methods icp_p2pl --out " + dir.file("out"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "ground truth: 0.60 m apart")) << r.output;
  const std::vector<std::string> icp = table_row(r.output, "ICP (point-to-plane)");
  ASSERT_EQ(icp.size(), 5u) << r.output;
  EXPECT_LT(std::stod(icp[1]), 0.05) << r.output;  // the 0.6 m offset recovered to centimetres
  EXPECT_EQ(icp[3], "yes");
  EXPECT_GT(png_size(dir.file("out/registration.png")).first, 0u);

  // Without ground truth the table has no errors and says why.
  const CliRun n = run("demo --source " + dir.file("a.bin") + " --target " + dir.file("b.bin") +
                       " --methods icp_p2p --out " + dir.file("out2"));
  ASSERT_EQ(n.exit_code, 0) << n.output;
  EXPECT_TRUE(contains(n.output, "no ground truth")) << n.output;
}

TEST(DemoCli, BadOptionsAndFilesAreClearErrors) {
  TempDir dir;
  write_room_pair(dir);
  const std::string a = dir.file("a.bin"), b = dir.file("b.bin");
  CliRun r = run("demo --source " + a + " --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, "--source and --target go together")) << r.output;
  r = run("demo --source " + dir.file("none.bin") + " --target " + b + " --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("none.bin"))) << r.output;
  r = run("demo --methods icp_p2p,no_such_method --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, "unknown method 'no_such_method'")) << r.output;
  write_bytes(dir.file("bad_gt.txt"), "1 0 0 0 1 0");
  r = run("demo --source " + a + " --target " + b + " --gt " + dir.file("bad_gt.txt") + " --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("bad_gt.txt") + ": a transform needs 16 numbers")) << r.output;
  r = run("demo --gt " + dir.file("gt.txt") + " --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, "--gt goes with --source/--target")) << r.output;
  r = run("demo --real --kitti-root " + dir.file("no_kitti") + " --out " + dir.file("o"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("no_kitti"))) << r.output;
  write_bytes(dir.file("a_file"), "x");
  r = run("demo --source " + a + " --target " + b + " --out " + dir.file("a_file"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("a_file") + ": exists and is not a folder")) << r.output;
}

TEST(DemoCli, RealKittiPair) {
  HDMNET_REQUIRE_SHARED(shared);
  TempDir dir;
  const CliRun r = run("demo --real --methods icp_p2pl --out " + dir.file("out"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "pair: real KITTI pair 00/")) << r.output;
  // The last pair of pairs_refined (frames 10 -> 0, 7.5 m): point-to-plane ICP registers it (docs/guide/evaluating.md).
  const std::vector<std::string> icp = table_row(r.output, "ICP (point-to-plane)");
  ASSERT_EQ(icp.size(), 5u) << r.output;
  EXPECT_LT(std::stod(icp[1]), 0.1) << r.output;  // 0.018 +- 0.010 m over the ten pairs in docs/guide/evaluating.md
  EXPECT_EQ(icp[3], "yes");
  EXPECT_GT(png_size(dir.file("out/keypoints.png")).first, 0u);
}

TEST(VisualizeCli, WritesBothPicturesAndScoresAgainstTheGroundTruth) {
  TempDir dir;
  write_room_pair(dir);
  const std::string out = dir.file("pictures/of/the/pair");  // parents are created
  write_bytes(dir.file("gt44.txt"), "1 0 0 -0.6\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const CliRun r = run("visualize " + dir.file("a.bin") + " " + dir.file("b.bin") + " --gt " + dir.file("gt44.txt") +
                       " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "T_target_source =")) << r.output;
  EXPECT_TRUE(contains(r.output, "against --gt: RTE ")) << r.output;
  for (const char* line : {"  layer 3: RTE ", "  layer 2: RTE ", "  layer 1: RTE ", "keypoint repeatability (1 m) ",
                           "most confident correspondences within 1 m of the truth"})
    EXPECT_TRUE(contains(r.output, line)) << line << "\n" << r.output;
  EXPECT_TRUE(contains(r.output, "wrote " + out + "/registration.png")) << r.output;
  EXPECT_TRUE(contains(r.output, "wrote " + out + "/keypoints.png")) << r.output;
  EXPECT_EQ(png_size(out + "/registration.png"), (std::pair<uint32_t, uint32_t>{1000, 1000}));
  EXPECT_EQ(png_size(out + "/keypoints.png"), (std::pair<uint32_t, uint32_t>{1800, 1200}));
  if (!trained_model_installed()) {
    EXPECT_TRUE(contains(r.output, "RANDOM WEIGHTS")) << r.output;
  }
  for (const auto& entry : fs::directory_iterator(out))  // atomic writes leave no temporary behind
    EXPECT_FALSE(contains(entry.path().filename().string(), ".tmp-")) << entry.path();
}

namespace {
// The numbers of each line of a text file.
std::vector<std::vector<double>> number_lines(const std::string& path) {
  std::vector<std::vector<double>> lines;
  std::istringstream in(read_bytes(path));
  for (std::string line; std::getline(in, line);) {
    std::istringstream l(line);
    lines.emplace_back();
    for (double v; l >> v;) lines.back().push_back(v);
  }
  return lines;
}
}  // namespace

TEST(VisualizeCli, WritesEveryLayersEstimateAndMatchesAndStartsTheFineLayersAtTheTruthWhenAsked) {
  TempDir dir;
  write_room_pair(dir);
  write_bytes(dir.file("gt.txt"), "1 0 0 -0.6\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const std::string pair = "visualize " + dir.file("a.bin") + " " + dir.file("b.bin") + " --gt " + dir.file("gt.txt");
  CliRun r = run(pair + " --fine-passes 1 --out " + dir.file("plain"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "wrote " + dir.file("plain") + "/matches.csv")) << r.output;
  const auto layers = number_lines(dir.file("plain/layers.txt"));
  ASSERT_EQ(layers.size(), 3u);
  for (const auto& l : layers) ASSERT_EQ(l.size(), 12u);
  // Line 1 is the result the command printed (its 4x4, row by row, 9 decimals).
  std::istringstream printed(r.output.substr(r.output.find("T_target_source =") + 17));
  for (int i = 0; i < 12; ++i) {
    double v = 0;
    printed >> v;
    EXPECT_NEAR(layers[0][static_cast<std::size_t>(i)], v, 1e-8) << i;
  }
  // matches.csv: a header, then layer 1, 2 and 3 rows, each with a confidence in [0, 1].
  std::istringstream csv(read_bytes(dir.file("plain/matches.csv")));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "layer,source_x,source_y,source_z,target_x,target_y,target_z,confidence");
  std::vector<int> per_layer(4, 0);
  int last = 1;
  while (std::getline(csv, line)) {
    std::vector<double> v;
    std::istringstream cells(line);
    for (std::string c; std::getline(cells, c, ',');) v.push_back(std::stod(c));
    ASSERT_EQ(v.size(), 8u) << line;
    const int layer = static_cast<int>(v[0]);
    ASSERT_TRUE(layer >= last && layer <= 3) << line;  // in layer order
    last = layer;
    ++per_layer[static_cast<std::size_t>(layer)];
    EXPECT_GE(v[7], 0.0);
    EXPECT_LE(v[7], 1.0);
  }
  EXPECT_GT(per_layer[1], per_layer[2]);
  EXPECT_GT(per_layer[2], per_layer[3]);
  EXPECT_GT(per_layer[3], 0);

  // Started at the truth, the fine layers move; the coarse layer (same sampling seed) does not.
  r = run(pair + " --fine-passes 1 --fine-from-gt --out " + dir.file("truth"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "the fine layers start at --gt")) << r.output;
  const auto from_truth = number_lines(dir.file("truth/layers.txt"));
  ASSERT_EQ(from_truth.size(), 3u);
  EXPECT_EQ(from_truth[2], layers[2]);
  // Without a truth to start from, it refuses.
  r = run("visualize " + dir.file("a.bin") + " " + dir.file("b.bin") + " --fine-from-gt --out " + dir.file("none"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, "--gt")) << r.output;
  EXPECT_FALSE(fs::exists(dir.file("none")));
}

TEST(VisualizeCli, BadGroundTruthOrMissingScansFailBeforeAnythingIsWritten) {
  TempDir dir;
  write_room_pair(dir);
  const std::string a = dir.file("a.bin"), b = dir.file("b.bin"), out = dir.file("out");
  write_bytes(dir.file("eleven.txt"), "1 0 0 0 0 1 0 0 0 0 1");
  CliRun r = run("visualize " + a + " " + b + " --gt " + dir.file("eleven.txt") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("eleven.txt") + ": a transform needs 16 numbers (4x4) or 12")) << r.output;
  EXPECT_TRUE(contains(r.output, "got 11")) << r.output;
  write_bytes(dir.file("sheared.txt"), "1 0.5 0 0 0 1 0 0 0 0 1 0");
  r = run("visualize " + a + " " + b + " --gt " + dir.file("sheared.txt") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("sheared.txt") + ": transform: the 3x3 block is not a rotation")) << r.output;
  r = run("visualize " + a + " " + b + " --gt " + dir.file("missing_gt.txt") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("missing_gt.txt") + ": no such file")) << r.output;
  r = run("visualize " + a + " " + dir.file("none.bin") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("none.bin"))) << r.output;
  EXPECT_FALSE(fs::exists(out));  // every input is checked before the folder is made
  r = run("visualize " + a + " " + b);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, "--out")) << r.output;
}
