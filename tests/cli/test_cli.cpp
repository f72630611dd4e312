#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "hdmnet/geometry/metrics.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/version.h"
#include "test_util.h"
#include "untrained_checkpoint.h"

using namespace hdmnet;
using hdmnet::test::read_bytes;
using hdmnet::test::TempDir;
using hdmnet::test::write_bytes;
namespace fs = std::filesystem;

namespace {
using hdmnet::test::CliRun;
using hdmnet::test::contains;
CliRun run(const std::string& args) { return hdmnet::test::run_command(HDMNET_CLI, args); }

// The ground truth of pair source -> target in an HRegNet pair list (a failed expectation when it is not listed).
hdmnet::Transform listed_pair(const std::string& list, const std::string& source, const std::string& target) {
  for (const auto& p : hdmnet::io::read_pair_list(list))
    if (p.source == source && p.target == target) return p.T_target_source;
  ADD_FAILURE() << list << " does not list " << source << " -> " << target;
  return hdmnet::Transform::Identity();
}

// `hdmnet register ARGS --json`: its JSON object, after checking that it exited 0.
nlohmann::json register_json(const std::string& args) {
  const CliRun r = run("register " + args + " --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return nlohmann::json::parse(r.output.substr(r.output.find('{')));
}

// `register --json`'s T_target_source.
hdmnet::Transform transform_of(const nlohmann::json& j) {
  hdmnet::Transform T;
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) T.matrix()(i, k) = j["T_target_source"][i][k].get<double>();
  return T;
}
std::string kitti_bin(std::initializer_list<float> values) {
  std::string b;
  for (float v : values) hdmnet::test::append_le(b, v);
  return b;
}
}  // namespace

TEST(Cli, VersionAndHelp) {
  const CliRun v = run("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_TRUE(contains(v.output, std::string("hdmnet ") + HDMNET_VERSION + "\n")) << v.output;
  EXPECT_TRUE(contains(v.output, "source revision: ")) << v.output;
  EXPECT_TRUE(contains(v.output, "model")) << v.output;
  for (const char* sub : {"info", "convert", "demo", "visualize"}) {
    const CliRun h = run(std::string(sub) + " --help");
    EXPECT_EQ(h.exit_code, 0) << sub;
    EXPECT_TRUE(contains(h.output, "Usage")) << h.output;
  }
  EXPECT_NE(run("").exit_code, 0);  // a subcommand is required
  EXPECT_NE(run("no-such-command").exit_code, 0);
}

TEST(Cli, InfoOnAHandWrittenScan) {
  TempDir dir;
  write_bytes(dir.file("a.bin"), kitti_bin({1, 2, 3, 0.5f, -4, 5, -6, 0.25f}));
  const CliRun r = run("info " + dir.file("a.bin"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "points:      2")) << r.output;
  EXPECT_TRUE(contains(r.output, "kitti")) << r.output;
  EXPECT_TRUE(contains(r.output, "-4.000 2.000 -6.000")) << r.output;
  const CliRun j = run("info --json " + dir.file("a.bin"));
  EXPECT_TRUE(contains(j.output, "\"points\": 2")) << j.output;
}

TEST(Cli, InfoCountsNonFinitePoints) {
  TempDir dir;
  write_bytes(dir.file("n.bin"), kitti_bin({1, 2, 3, 0, NAN, 0, 0, 0, 1, 1, 1, 0}));
  const CliRun r = run("info " + dir.file("n.bin"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "non-finite:  1")) << r.output;
}

TEST(Cli, TruncatedBinIsAClearErrorWithNonZeroExit) {
  TempDir dir;
  std::string bytes = kitti_bin({1, 2, 3, 0.5f, 4, 5, 6, 0.25f});
  bytes.resize(bytes.size() - 3);
  write_bytes(dir.file("t.bin"), bytes);
  const CliRun r = run("info " + dir.file("t.bin"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_TRUE(contains(r.output, dir.file("t.bin"))) << r.output;
  EXPECT_TRUE(contains(r.output, "multiple of 16")) << r.output;
  const CliRun missing = run("info " + dir.file("none.bin"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_TRUE(contains(missing.output, "no such file")) << missing.output;
}

TEST(Cli, ConvertVoxelisesSamplesAndWritesEveryFormat) {
  TempDir dir;
  std::string bytes;
  for (int i = 0; i < 200; ++i)
    for (float v : {static_cast<float>(i), 0.f, 0.f, 0.1f}) hdmnet::test::append_le(bytes, v);
  write_bytes(dir.file("in.bin"), bytes);
  for (const char* ext : {"pcd", "ply", "bin", "pcd.bin"}) {
    const std::string out = dir.file(std::string("out.") + ext);
    const CliRun r = run("convert " + dir.file("in.bin") + " " + out + " --voxel 2 --sample 64 --seed 3");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(io::read_point_cloud(out).size(), 64u) << ext;  // 100 voxels of 2 m, sampled to 64
  }
}

TEST(Cli, FailedConvertLeavesTheExistingOutputUntouched) {
  TempDir dir;
  write_bytes(dir.file("bad.bin"), "0123456");  // 7 bytes: not a KITTI scan
  write_bytes(dir.file("keep.ply"), "precious");
  const CliRun r = run("convert " + dir.file("bad.bin") + " " + dir.file("keep.ply"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(read_bytes(dir.file("keep.ply")), "precious");
  for (const auto& entry : fs::directory_iterator(dir.path()))  // no temporary left behind
    EXPECT_FALSE(contains(entry.path().filename().string(), ".tmp-")) << entry.path();
}

TEST(Cli, InfoOnRealKittiScan) {
  HDMNET_REQUIRE_SHARED(shared);
  const CliRun r = run("info " + shared + "/data/kitti00/sequences/00/velodyne/000000.bin");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "points:      124668")) << r.output;
}

TEST(Cli, RegisterPrintsTheTransformAsJsonAndSaysWhenWeightsAreRandom) {
  TempDir dir;
  // Two views of a box-shaped room (walls and floor), 1 m apart.
  std::string a, b;
  for (int i = 0; i < 6000; ++i) {
    const float u = static_cast<float>(i % 100) * 0.2f - 10.f, v = static_cast<float>(i / 100) * 0.1f;
    const float pts[3][3] = {{u, -5.f, v - 1.7f}, {u, 5.f, v - 1.7f}, {u, v - 3.f, -1.7f}};
    for (const auto& p : pts) {
      for (float c : {p[0], p[1], p[2], 0.5f}) hdmnet::test::append_le(a, c);
      for (float c : {p[0] - 1.f, p[1], p[2], 0.5f}) hdmnet::test::append_le(b, c);
    }
  }
  write_bytes(dir.file("a.bin"), a);
  write_bytes(dir.file("b.bin"), b);
  // Untrained weights, whether or not a shipped model is installed: every output must say so.
  const std::string untrained = dir.file("untrained.pt");
  hdmnet::test::write_untrained_checkpoint(untrained);
  const std::string model = " --model " + untrained;
  const CliRun r = run("register " + dir.file("a.bin") + " " + dir.file("b.bin") + model + " --json --out " +
                       dir.file("aligned.ply"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  ASSERT_EQ(j["T_target_source"].size(), 4u);
  for (const auto& row : j["T_target_source"]) EXPECT_EQ(row.size(), 4u);
  EXPECT_EQ(j["T_target_source"][3], nlohmann::json::array({0.0, 0.0, 0.0, 1.0}));
  EXPECT_FALSE(j["trained"].get<bool>());
  EXPECT_TRUE(contains(j["model"].get<std::string>(), "RANDOM WEIGHTS"));
  EXPECT_EQ(j["model_id"].get<std::string>().rfind("untrained, fnv1a64:", 0), 0u) << j["model_id"];
  for (const char* k : {"read", "preprocess", "network", "end_to_end"}) EXPECT_TRUE(j["timings_ms"].contains(k)) << k;
  EXPECT_EQ(io::read_point_cloud(dir.file("aligned.ply")).size(), 18000u);
  const CliRun text = run("register " + dir.file("a.bin") + " " + dir.file("b.bin") + model);
  EXPECT_TRUE(contains(text.output, "warning: RANDOM WEIGHTS")) << text.output;
  EXPECT_TRUE(contains(text.output, "T_target_source =")) << text.output;
  const CliRun missing = run("register " + dir.file("a.bin") + " " + dir.file("none.bin"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_TRUE(contains(missing.output, "none.bin")) << missing.output;
}

TEST(Cli, ShippedModelRegistersTheFarthestRealPair) {
  // The shipped model is used without --model and registers the real KITTI pair 10 -> 0 (7.5 m apart, the farthest of
  // ../shared/data/kitti00's pairs) within the benchmark's success criterion against the ICP-refined ground truth.
  HDMNET_REQUIRE_SHARED(shared);
  if (std::getenv("HDMNET_MODEL") || !fs::exists(fs::path(HDMNET_SOURCE_DIR) / "models/hdmnet_kitti.pt"))
    GTEST_SKIP() << "no shipped model (models/hdmnet_kitti.pt) in this checkout";
  const std::string root = shared + "/data/kitti00";
  const std::string velo = root + "/sequences/00/velodyne/";
  const hdmnet::Transform T_gt = listed_pair(root + "/pairs_refined/00.txt", "000010", "000000");
  auto error_of = [&](const std::string& extra) {
    const auto j = register_json(velo + "000010.bin " + velo + "000000.bin" + extra);
    EXPECT_TRUE(j["trained"].get<bool>());
    return hdmnet::geometry::evaluate_pair(transform_of(j), T_gt);
  };
  const hdmnet::geometry::PairError net = error_of("");
  EXPECT_TRUE(net.success) << "RTE " << net.rte_m << " m, RRE " << net.rre_deg << " deg";
  // Refined by ICP: within the ground truth's own accuracy (a few centimetres, a tenth of a degree).
  const hdmnet::geometry::PairError refined = error_of(" --refine icp");
  EXPECT_LT(refined.rte_m, 0.1);
  EXPECT_LT(refined.rre_deg, 0.2);
}

TEST(Cli, SensorPicksTheModelForItAndAScanOfAnotherSensorIsSaidToBe) {
  // Real nuScenes LIDAR_TOP scans (32 beams, x right): `--sensor nuscenes` takes the HDL-32E model in the scans' own
  // axes and registers the pair within the success criterion, with nothing to warn about; the KITTI model, given the
  // mounting, warns that the scan's beams are not its sensor's.
  HDMNET_REQUIRE_SHARED(shared);
  if (std::getenv("HDMNET_MODEL") || !fs::exists(fs::path(HDMNET_SOURCE_DIR) / "models/hdmnet_hdl32e.pt"))
    GTEST_SKIP() << "no shipped HDL-32E model (models/hdmnet_hdl32e.pt) in this checkout";
  const std::string root = shared + "/data/nuscenes_lidar_top";
  const std::string velo = root + "/sequences/91/velodyne/";
  const hdmnet::Transform T_gt = listed_pair(root + "/pairs/91.txt", "000000", "000002");
  auto json_of = [&](const std::string& extra) {
    return register_json(velo + "000000.bin " + velo + "000002.bin" + extra);
  };
  const auto j = json_of(" --sensor nuscenes");
  EXPECT_NE(j["model"].get<std::string>().find("hdmnet_hdl32e.pt"), std::string::npos);
  EXPECT_EQ(j["warning"], "");
  const hdmnet::geometry::PairError e = hdmnet::geometry::evaluate_pair(transform_of(j), T_gt);
  EXPECT_TRUE(e.success) << "RTE " << e.rte_m << " m, RRE " << e.rre_deg << " deg";
  const auto kitti = json_of(" --sensor-mounting nuscenes");
  EXPECT_NE(kitti["warning"].get<std::string>().find("(hdl64e)"), std::string::npos) << kitti.dump();
  // A sensor with no shipped model is an error naming the file it looked for.
  const CliRun none = run("register " + velo + "000000.bin " + velo + "000002.bin --sensor vlp16");
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE(none.output.find("hdmnet_vlp16.pt"), std::string::npos) << none.output;
}

TEST(Cli, DegenerateCloudsAreRefusedNamingTheFile) {
  TempDir dir;
  std::string scan, ten, repeated, zeros, line;
  for (int i = 0; i < 20000; ++i) {  // a usable scan: a 40 m x 40 m floor with a wall
    const float u = static_cast<float>(i % 200) * 0.2f - 20.f, v = static_cast<float>(i / 200) * 0.4f - 20.f;
    for (float c : {u, v, i % 2 ? -1.7f : 3.f + 0.001f * v, 0.5f}) hdmnet::test::append_le(scan, c);
    for (float c : {3.f, 4.f, 5.f, 0.5f}) hdmnet::test::append_le(repeated, c);
    for (float c : {0.f, 0.f, 0.f, 0.f}) hdmnet::test::append_le(zeros, c);
    for (float c : {0.01f * static_cast<float>(i), 0.f, 0.f, 0.f}) hdmnet::test::append_le(line, c);  // 200 m
    if (i < 10)
      for (float c : {static_cast<float>(i), 1.f, 2.f, 0.f}) hdmnet::test::append_le(ten, c);
  }
  write_bytes(dir.file("scan.bin"), scan);
  for (const auto& [name, bytes, why] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"ten.bin", ten, "10 points after voxelisation"},
           {"repeated.bin", repeated, "1 point after voxelisation"},
           {"zeros.bin", zeros, "1 point after voxelisation"},
           {"line.bin", line, "the points lie on a line"}}) {
    write_bytes(dir.file(name), bytes);
    const CliRun r = run("register " + dir.file("scan.bin") + " " + dir.file(name));
    EXPECT_EQ(r.exit_code, 1) << name << ": " << r.output;
    EXPECT_TRUE(contains(r.output, dir.file(name) + ": target cannot be registered: " + why)) << r.output;
  }
  const CliRun src = run("register " + dir.file("ten.bin") + " " + dir.file("scan.bin"));
  EXPECT_TRUE(contains(src.output, dir.file("ten.bin") + ": source cannot be registered")) << src.output;
}
