// `hdmnet simulate` and `hdmnet pairs` as a user runs them: the documented flags, the refusal to
// overwrite, the realism comparison and the pair lists.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>

#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;

namespace {
using hdmnet::test::CliRun;
using hdmnet::test::contains;
CliRun run(const std::string& args) { return hdmnet::test::run_command(HDMNET_CLI, args); }
}  // namespace

TEST(SimulateCli, WritesAKittiDatasetAndRefusesToOverwriteIt) {
  hdmnet::test::TempDir dir;
  const std::string out = dir.file("sim");
  const CliRun r = run("simulate --out " + out + " --sequences 00,02 --frames 3 --seed 7 --scene urban --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "sequence 02: urban")) << r.output;
  EXPECT_TRUE(contains(r.output, "wrote 6 scans")) << r.output;
  EXPECT_EQ(load_kitti_sequence(out, 2).num_frames(), 3u);
  EXPECT_TRUE(fs::exists(out + "/simulation.json"));

  const CliRun again = run("simulate --out " + out + " --sequences 00 --frames 2");
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_TRUE(contains(again.output, "already holds a dataset")) << again.output;
  EXPECT_TRUE(contains(again.output, "--overwrite")) << again.output;
  const CliRun over = run("simulate --out " + out + " --sequences 00 --frames 2 --overwrite");
  EXPECT_EQ(over.exit_code, 0) << over.output;
  EXPECT_EQ(load_kitti_sequence(out, 0).num_frames(), 2u);

  // Lists (i, i + 1) from the poses, one file per sequence, HRegNet's format.
  const CliRun p = run("pairs --root " + out + " --sequences 00,02 --gap 1 --out " + dir.file("pairs"));
  ASSERT_EQ(p.exit_code, 0) << p.output;
  const auto list = io::read_pair_list(dir.file("pairs/02.txt"));
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].source, "000000");
  EXPECT_EQ(list[0].target, "000001");
  EXPECT_EQ(io::read_pair_list(dir.file("pairs/00.txt")).size(), 1u);
  EXPECT_NE(run("pairs --root " + dir.file("nothing") + " --sequences 00 --out " + dir.file("p2")).exit_code, 0);
}

TEST(SimulateCli, BadFlagsAreRefused) {
  hdmnet::test::TempDir dir;
  const CliRun backwards = run("simulate --out " + dir.file("a") + " --sequences 10-02");
  EXPECT_EQ(backwards.exit_code, 1);
  EXPECT_TRUE(contains(backwards.output, "runs backwards")) << backwards.output;
  const CliRun moon = run("simulate --out " + dir.file("b") + " --scene moon --frames 1");
  EXPECT_EQ(moon.exit_code, 1);
  EXPECT_TRUE(contains(moon.output, "moon")) << moon.output;
  EXPECT_FALSE(fs::exists(dir.file("b") + "/sequences"));
  EXPECT_NE(run("simulate --sequences 00 --frames 0").exit_code, 0);  // --out is required, frames positive
}

TEST(SimulateCli, NuscenesLayoutUsesThe32BeamSensor) {
  hdmnet::test::TempDir dir;
  const std::string out = dir.file("nu");
  const CliRun r = run("simulate --out " + out + " --layout nuscenes --sequences 01 --frames 3 --scene residential");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* t : {"scene", "sample", "sample_data", "ego_pose", "calibrated_sensor", "sensor", "log"})
    EXPECT_TRUE(fs::exists(out + "/v1.0-sim/" + t + ".json")) << t;
  std::size_t scans = 0;
  for (const auto& e : fs::directory_iterator(out + "/samples/LIDAR_TOP")) scans += e.path().string().size() > 8;
  EXPECT_EQ(scans, 3u);
  EXPECT_NE(run("simulate --out " + dir.file("nu2") + " --layout nuscenes --sensor hdl64e --frames 2").exit_code, 0);
}

TEST(SimulateCli, ComparesWithRealScans) {
  HDMNET_REQUIRE_SHARED(shared);
  hdmnet::test::TempDir dir;
  const std::string out = dir.file("sim");
  const CliRun r = run("simulate --out " + out + " --sequences 00 --frames 2 --compare-real " + shared +
                       "/data/kitti00 --compare-frames 2 --bev " + dir.file("bev.png"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "| points per scan |")) << r.output;
  EXPECT_TRUE(contains(r.output, "points per beam, beams 56-63")) << r.output;
  ASSERT_TRUE(fs::exists(dir.file("bev.png")));
  EXPECT_EQ(hdmnet::test::read_bytes(dir.file("bev.png")).substr(1, 3), "PNG");
}
