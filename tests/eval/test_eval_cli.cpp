// `hdmnet eval` and `hdmnet eval-merge` as a user runs them: exit codes, output, files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eval/mini_kitti.h"
#include "hdmnet/eval/records.h"
#include "hdmnet/methods/verification.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "test_util.h"
#include "untrained_checkpoint.h"

namespace hdmnet {
namespace {

namespace fs = std::filesystem;

using hdmnet::test::CliRun;
using hdmnet::test::contains;
CliRun run(const std::string& args) { return hdmnet::test::run_command(HDMNET_CLI, args); }

std::string dataset_args() {
  return "--dataset kitti --root " + test::mini().root() + " --sequences 00 --gap 2 --num-points 4096 --threads 1";
}

nlohmann::json methods_without_times(const std::string& summary_path) {
  std::ifstream in(summary_path);
  nlohmann::json s = nlohmann::json::parse(in);
  for (auto& [name, m] : s["methods"].items())
    for (const char* k : {"time_ms_mean", "time_ms_median", "method_time_ms_mean", "method_time_ms_median"}) m.erase(k);
  return s["methods"];
}

TEST(EvalCli, OneCommandProducesEverything) {
  test::TempDir out;
  const CliRun r = run("eval " + dataset_args() + " --methods identity,icp_p2pl --out " + out.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "| Method | RTE (m) | RRE (°) | Recall | Time (ms) | Method time (ms) |")) << r.output;
  EXPECT_TRUE(contains(r.output, "| ICP (point-to-plane) |")) << r.output;
  EXPECT_TRUE(contains(r.output, "eval 5/5")) << "plain progress lines when not a terminal: " << r.output;
  for (const char* f : {"pairs.csv", "summary.json", "table.md", "options.json", "recall_rte.png", "recall_rre.png",
                        "recall_curves.png"})
    EXPECT_TRUE(fs::exists(out.path() / f)) << f;
  // Running it again resumes: nothing is computed.
  const CliRun again = run("eval " + dataset_args() + " --methods identity,icp_p2pl --out " + out.path().string());
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(contains(again.output, "resumed: 10 records")) << again.output;
}

TEST(EvalCli, ShardsAndMerge) {
  test::TempDir single, a, b, merged;
  const std::string methods = " --methods identity,icp_p2pl --no-progress";
  ASSERT_EQ(run("eval " + dataset_args() + methods + " --out " + single.path().string()).exit_code, 0);
  ASSERT_EQ(run("eval " + dataset_args() + methods + " --shard 0/2 --out " + a.path().string()).exit_code, 0);
  ASSERT_EQ(run("eval " + dataset_args() + methods + " --shard 1/2 --out " + b.path().string()).exit_code, 0);
  const CliRun m =
      run("eval-merge --out " + merged.path().string() + " " + a.path().string() + " " + b.path().string());
  ASSERT_EQ(m.exit_code, 0) << m.output;
  EXPECT_TRUE(contains(m.output, "5 pairs, 10 records")) << m.output;
  EXPECT_EQ(methods_without_times(merged.file("summary.json")), methods_without_times(single.file("summary.json")));
  const CliRun missing = run("eval-merge --out " + merged.path().string() + " " + a.path().string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(contains(missing.output, "shards missing: 1 of 2")) << missing.output;
}

// nuScenes from its tables (the data library's reader), on a small dataset in that layout written by the simulator.
TEST(EvalCli, NuScenesFromTables) {
  test::TempDir data, out;
  const CliRun sim = run("simulate --layout nuscenes --sequences 00 --frames 6 --out " + data.path().string());
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const CliRun r = run("eval --dataset nuscenes --root " + data.path().string() +
                       " --nuscenes-version v1.0-sim --methods identity,icp_p2pl --threads 1 --no-progress --out " +
                       out.path().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "nuScenes")) << r.output;
  std::ifstream in(out.file("options.json"));
  const nlohmann::json o = nlohmann::json::parse(in);
  EXPECT_EQ(o["preprocess"]["num_points"], 8192);  // the nuScenes default
  EXPECT_EQ(o["dataset"]["gap"], 2);
  EXPECT_EQ(o["num_pairs_shard"], 4);  // key frames (k, k+2) of one 6-frame scene
}

TEST(EvalCli, BadInputExitsWithAClearMessage) {
  test::TempDir out;
  const std::string o = " --out " + out.path().string();
  struct Case {
    std::string args, message;
  };
  for (const Case& c : std::vector<Case>{
           {"eval " + dataset_args() + " --methods icp_p2pl,sift" + o, "unknown method 'sift'"},
           {"eval " + dataset_args() + " --shard 2/2" + o, "--shard must be I/N"},
           {"eval " + dataset_args() + " --method-option ransac.max_iterations=5 --methods icp_p2p" + o,
            "not among --methods"},
           {"eval --root " + out.file("none") + o, "no such dataset folder"},
           {"eval --root " + test::mini().root() + " --sequences 00 --pairs-dir " + out.path().string() + o, "00.txt"},
           {"eval " + dataset_args(), "--out is required"},
           {"eval-merge --out " + out.file("m") + " " + out.file("nothing"), "options.json"}}) {
    const CliRun r = run(c.args);
    EXPECT_EQ(r.exit_code, 1) << c.args << "\n" << r.output;
    EXPECT_TRUE(contains(r.output, c.message)) << c.args << "\n" << r.output;
  }
  const CliRun list = run("eval --list-methods");
  EXPECT_EQ(list.exit_code, 0);
  for (const char* m : {"identity", "icp_p2p", "icp_p2pl", "fgr", "ransac"}) EXPECT_TRUE(contains(list.output, m));
}

TEST(EvalCli, HdmnetRunsThroughTheCommonInterface) {
  // With untrained weights the network must still run on every pair through the common interface, alone and refined
  // by ICP, and say the weights are not trained. A missing --model is an error naming the file.
  test::TempDir out;
  const std::string untrained = out.file("untrained.pt");
  test::write_untrained_checkpoint(untrained);
  const CliRun r = run("eval " + dataset_args() + " --methods hdmnet,hdmnet_icp --model " + untrained +
                       " --limit 2 --no-progress --out " + out.file("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "| HDMNet |")) << r.output;
  EXPECT_TRUE(contains(r.output, "| HDMNet + ICP |")) << r.output;
  EXPECT_TRUE(contains(r.output, "RANDOM WEIGHTS")) << "untrained weights must be said: " << r.output;
  std::ifstream csv(out.file("run/pairs.csv"));
  const std::string text((std::istreambuf_iterator<char>(csv)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(contains(text, "hdmnet_icp")) << text;
  const CliRun bad = run("eval " + dataset_args() + " --methods hdmnet --model /nonexistent.pt --no-progress --out " +
                         out.file("bad"));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_TRUE(contains(bad.output, "/nonexistent.pt")) << bad.output;
  const CliRun stray = run("eval " + dataset_args() + " --methods icp_p2pl --model " + untrained +
                           " --no-progress --out " + out.file("stray"));
  EXPECT_NE(stray.exit_code, 0);
  EXPECT_TRUE(contains(stray.output, "--model")) << stray.output;
}

TEST(EvalCli, CompareRunsOfOneMethodWithOtherOptions) {
  // Two runs of ICP that differ only in the method's options, side by side; each row equals its own run's.
  test::TempDir out;
  const std::string a = out.file("a"), b = out.file("b");
  ASSERT_EQ(run("eval " + dataset_args() + " --methods icp_p2pl --no-progress --out " + a).exit_code, 0);
  ASSERT_EQ(run("eval " + dataset_args() +
                " --methods identity,icp_p2pl --method-option icp_p2pl.max_iterations=1 "
                "--no-progress --out " +
                b)
                .exit_code,
            0);
  const CliRun r = run("eval-compare --method icp_p2pl --out " + out.file("cmp") + " " + a + "=thirty " + b + "=one");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, "| thirty |")) << r.output;
  EXPECT_TRUE(contains(r.output, "| one |")) << r.output;
  for (const char* f : {"summary.json", "table.md", "recall_curves.png"}) EXPECT_TRUE(fs::exists(out.file("cmp/") + f));
  const auto own_a = methods_without_times(a + "/summary.json"), own_b = methods_without_times(b + "/summary.json");
  const auto cmp = methods_without_times(out.file("cmp/summary.json"));
  for (const char* k : {"recall", "rte_mean_m", "rre_mean_deg", "pairs"}) {
    EXPECT_EQ(cmp["run0"][k], own_a["icp_p2pl"][k]) << k;
    EXPECT_EQ(cmp["run1"][k], own_b["icp_p2pl"][k]) << k;
  }
  // Other pairs, or a method the run lacks, are refused with the folder named.
  const std::string c = out.file("c");
  ASSERT_EQ(run("eval " + dataset_args() + " --methods icp_p2pl --limit 2 --no-progress --out " + c).exit_code, 0);
  const CliRun other = run("eval-compare --method icp_p2pl --out " + out.file("cmp2") + " " + a + " " + c);
  EXPECT_NE(other.exit_code, 0);
  EXPECT_TRUE(contains(other.output, c)) << other.output;
  const CliRun lacks = run("eval-compare --method identity --out " + out.file("cmp3") + " " + b + " " + a);
  EXPECT_NE(lacks.exit_code, 0);
  EXPECT_TRUE(contains(lacks.output, "no method 'identity'")) << lacks.output;
}

TEST(EvalCli, AnotherModelUnderTheSamePathIsNotResumed) {
  // Replacing (or recalibrating) the model file must not let a second run reuse the first model's records.
  test::TempDir out;
  const std::string model = out.file("model.pt");
  test::write_untrained_checkpoint(model, 1);
  const std::string args = "eval " + dataset_args() + " --methods hdmnet --model " + model +
                           " --limit 1 --no-progress --out " + out.file("run");
  ASSERT_EQ(run(args).exit_code, 0);
  const CliRun same = run(args);
  EXPECT_EQ(same.exit_code, 0) << same.output;
  EXPECT_TRUE(contains(same.output, "resumed: 1 records")) << same.output;
  test::write_untrained_checkpoint(model, 2);  // other weights, same path
  const CliRun other = run(args);
  EXPECT_NE(other.exit_code, 0) << other.output;
  EXPECT_TRUE(contains(other.output, "model_fingerprint")) << other.output;
  // The library names the options by their fields (`out_dir`, `overwrite`); the command line shows its flags.
  EXPECT_TRUE(contains(other.output, "use another --out, or --overwrite")) << other.output;
  EXPECT_FALSE(contains(other.output, "`")) << other.output;
}

TEST(EvalCli, CalibrateStoresTheVerificationsThresholdsWithTheModel) {
  const std::string shipped = std::string(HDMNET_SOURCE_DIR) + "/models/hdmnet_kitti.pt";
  if (!fs::exists(shipped)) GTEST_SKIP() << "no shipped model at " << shipped;
  test::TempDir out;
  const std::string model = out.file("calibrated.pt"), dir = out.file("cal");
  const CliRun r = run("calibrate --model " + shipped + " --root " + test::mini().root() +
                       " --sequences 00 --gap 2 --threads 1 --verification --turns 90,180 --turned-every 2 --out " +
                       dir + " --write-model " + model);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Recounted from the three evaluations it wrote: the 5 pairs, and pairs 0, 2 and 4 turned by 90 and by 180 deg.
  std::size_t estimates = 0, failures = 0;
  for (const std::string& d : {dir, dir + "/turned_90", dir + "/turned_180"})
    for (const PairRecord& p : read_pairs_csv(d + "/pairs.csv").records) {
      estimates += p.has_estimate;
      failures += p.has_estimate && !(p.rte_m < 2 && p.rre_deg < 5);
    }
  EXPECT_EQ(estimates, 11u);
  std::ifstream in(dir + "/verification.json");
  const nlohmann::json v = nlohmann::json::parse(in);
  EXPECT_EQ(v.at("estimates").get<std::size_t>(), estimates);
  EXPECT_EQ(v.at("failures").get<std::size_t>(), failures);
  EXPECT_GT(failures, 0u) << "the turned pairs fail the network alone";
  // The model holds the same numbers, which the verification then takes as this model's thresholds.
  const auto stored = model::model_metadata_numbers(model, model::kVerificationMetadataKey);
  for (const auto& [name, value] : v.items())
    if (value.is_number()) {
      ASSERT_TRUE(stored.count(name)) << name;
      EXPECT_DOUBLE_EQ(stored.at(name), value.get<double>()) << name;
    }
  EXPECT_TRUE(model::model_metadata_numbers(shipped, model::kVerificationMetadataKey).empty());
}

}  // namespace
}  // namespace hdmnet

namespace hdmnet {
namespace {

TEST(EvalCli, VerificationReproducesTheShippedThresholds) {
  // The records the compiled-in thresholds were chosen on (runs/verification/calibration) give them again.
  const fs::path calibration = fs::path(HDMNET_SOURCE_DIR) / "runs/verification/calibration";
  if (!fs::exists(calibration / "val0607/pairs.csv")) GTEST_SKIP() << calibration << " is absent";
  std::string folders;
  for (const auto& e : fs::directory_iterator(calibration))
    if (fs::exists(e.path() / "pairs.csv")) folders += " " + e.path().string();
  const CliRun r = run("verification" + folders);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const VerificationOptions o = VerificationOptions::calibrated();
  char expected[200];
  std::snprintf(expected, sizeof expected,
                "  min_overlap %.4f  max_slip_ratio %.4f  max_turn_ratio %.4f  min_constraint %.4f", o.min_overlap,
                o.max_slip_ratio, o.max_turn_ratio, o.min_constraint);
  EXPECT_TRUE(contains(r.output, expected)) << r.output;
  EXPECT_TRUE(contains(r.output, "chosen on 2960 estimates of 9 folders")) << r.output;

  // Given thresholds, scored; a folder that is not a result folder is an error naming its pairs.csv.
  const CliRun given = run("verification --thresholds 0.5,1.1,1.2,0 " + (calibration / "val0607").string());
  EXPECT_EQ(given.exit_code, 0) << given.output;
  EXPECT_TRUE(contains(given.output, "min_overlap 0.5000  max_slip_ratio 1.1000")) << given.output;
  test::TempDir empty;
  const CliRun bad = run("verification " + empty.path().string());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_TRUE(contains(bad.output, (empty.path() / "pairs.csv").string())) << bad.output;
  EXPECT_NE(run("verification --thresholds 0.5,1.1 " + (calibration / "val0607").string()).exit_code, 0);
}

}  // namespace
}  // namespace hdmnet
