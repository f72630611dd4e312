// The evaluation harness end to end on a small synthetic dataset in the KITTI layout: outputs and their fields,
// shard + merge equals a single run, resume skips finished pairs, failures are recorded and the run goes on.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eval/mini_kitti.h"
#include "hdmnet/classical/methods.h"
#include "hdmnet/core/error.h"
#include "hdmnet/eval/evaluate.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/methods/default_registry.h"
#include "test_util.h"

namespace hdmnet {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using test::mini;

EvalOptions base_options(const std::string& out) {
  EvalOptions o;
  o.data.dataset = "kitti";
  o.data.root = mini().root();
  o.data.sequences = "00";
  o.data.gap = 2;
  o.methods = {"identity", "icp_p2pl"};
  o.out_dir = out;
  o.threads = 2;
  o.preprocess.num_points = 4096;
  o.progress = false;
  return o;
}

json read_json(const std::string& path) {
  std::ifstream in(path);
  return json::parse(in);
}

// summary.json without what legitimately differs between runs: timings and the shard description.
json comparable(json s) {
  s.erase("shard");
  for (auto& [name, m] : s["methods"].items())
    for (const char* k : {"time_ms_mean", "time_ms_median", "method_time_ms_mean", "method_time_ms_median"}) m.erase(k);
  return s;
}

std::vector<std::string> csv_lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

TEST(Evaluate, WritesEveryOutputWithItsFields) {
  test::TempDir out;
  const EvalReport r = run_evaluation(base_options(out.path().string()), default_method_registry());
  EXPECT_EQ(r.pairs, 5u);
  EXPECT_EQ(r.rows_run, 10u);
  EXPECT_TRUE(r.complete);

  // pairs.csv: a header and a row per pair and method, parseable.
  const auto csv = read_pairs_csv(out.file("pairs.csv"));
  ASSERT_EQ(csv.records.size(), 10u);
  for (const auto& rec : csv.records) {
    EXPECT_TRUE(rec.valid) << rec.id << " " << rec.method << ": " << rec.error;
    EXPECT_GT(rec.time_end_to_end_ms, rec.time_method_ms);
    EXPECT_TRUE(rec.has_estimate);
  }
  // icp_p2pl from the identity on 3 m / 4 deg offsets of a structured scene: most recovered.
  const json s = read_json(out.file("summary.json"));
  const json& icp = s["methods"]["icp_p2pl"];
  for (const char* k : {"label", "pairs", "successes", "recall", "rte_mean_m", "rte_std_m", "rre_mean_deg",
                        "rre_std_deg", "valid", "failed", "time_ms_mean", "time_ms_median", "method_time_ms_mean",
                        "method_time_ms_median", "recall_curve_rte", "recall_curve_rre"})
    EXPECT_TRUE(icp.contains(k)) << k;
  EXPECT_EQ(icp["pairs"], 5);
  EXPECT_GE(icp["recall"].get<double>(), 0.8);
  EXPECT_EQ(icp["recall"].get<double>(), icp["successes"].get<double>() / 5);
  EXPECT_LT(icp["rte_mean_m"].get<double>(), 0.1);
  EXPECT_EQ(icp["recall_curve_rte"]["thresholds_m"].size(), 201u);
  EXPECT_DOUBLE_EQ(icp["recall_curve_rte"]["thresholds_m"].back().get<double>(), 2.0);
  EXPECT_EQ(s["pairs"], 5);
  EXPECT_EQ(s["complete"], true);
  // The identity's RTE is the ground-truth offset: 3.0-3.1 m for (i, i+2), so it fails everywhere.
  EXPECT_EQ(s["methods"]["identity"]["successes"], 0);
  EXPECT_TRUE(s["methods"]["identity"]["rte_mean_m"].is_null());

  // options.json: the resolved options, including method defaults.
  const json o = read_json(out.file("options.json"));
  EXPECT_EQ(o["preprocess"]["num_points"], 4096);
  EXPECT_EQ(o["method_options"]["icp_p2pl"]["max_correspondence_distance_m"], "1");
  EXPECT_EQ(o["dataset"]["gap"], 2);
  EXPECT_EQ(o["num_pairs_total"], 5);

  const std::string table = test::read_bytes(out.file("table.md"));
  EXPECT_NE(table.find("| ICP (point-to-plane) |"), std::string::npos) << table;
  EXPECT_EQ(table, r.table_markdown);

  // The recall curves: PNG files of the configured size (the grid: two panels side by side).
  auto size_of = [](const std::string& path) {
    const std::string b = test::read_bytes(path);
    EXPECT_EQ(b.substr(1, 3), "PNG");
    auto be32 = [&](std::size_t i) {
      return (uint32_t(uint8_t(b[i])) << 24) | (uint32_t(uint8_t(b[i + 1])) << 16) |
             (uint32_t(uint8_t(b[i + 2])) << 8) | uint32_t(uint8_t(b[i + 3]));
    };
    return std::make_pair(be32(16), be32(20));
  };
  EXPECT_EQ(size_of(out.file("recall_rte.png")), std::make_pair(800u, 600u));
  EXPECT_EQ(size_of(out.file("recall_rre.png")), std::make_pair(800u, 600u));
  EXPECT_EQ(size_of(out.file("recall_curves.png")), std::make_pair(1600u, 600u));
}

TEST(Evaluate, SourceYawTurnsTheSourceAndItsGroundTruth) {
  // The identity's errors against T_target_source * Rz(yaw)^-1, computed here from the poses (Tr = identity).
  test::TempDir out;
  EvalOptions o = base_options(out.path().string());
  o.methods = {"identity"};
  o.source_yaw_deg = 30;
  run_evaluation(o, default_method_registry());
  const auto records = read_pairs_csv(out.file("pairs.csv")).records;
  ASSERT_EQ(records.size(), 5u);
  Transform Rz = Transform::Identity();
  Rz.linear() = Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (std::size_t i = 0; i < records.size(); ++i) {
    EXPECT_EQ(records[i].id,
              "00/" + io::frame_name(static_cast<int>(i)) + "-" + io::frame_name(static_cast<int>(i) + 2));
    const Transform truth = mini().poses[i + 2].inverse() * mini().poses[i] * Rz.inverse();
    const geometry::PairError e = geometry::evaluate_pair(Transform::Identity(), truth);
    EXPECT_NEAR(records[i].rre_deg, e.rre_deg, 1e-6) << records[i].id;
    EXPECT_NEAR(records[i].rte_m, e.rte_m, 1e-6) << records[i].id;
    EXPECT_GT(records[i].rre_deg, 20) << "the turn shows in the identity's rotation error";
  }
  // The turn is part of the run's options: a run without it does not resume this one.
  EXPECT_EQ(read_json(out.file("options.json"))["source_yaw_deg"], 30.0);
  o.source_yaw_deg = 0;
  EXPECT_THROW(run_evaluation(o, default_method_registry()), Error);
}

// Bit-identical with one thread per method: with more, Open3D's OpenMP reductions sum in a varying order, and any
// two runs (sharded or not) differ in the last digits (~1e-11 deg).
TEST(Evaluate, ShardsMergedEqualASingleRun) {
  test::TempDir single, s0, s1, s2, merged;
  EvalOptions one = base_options(single.path().string());
  one.threads = 1;
  run_evaluation(one, default_method_registry());
  for (int i = 0; i < 3; ++i) {
    EvalOptions o = base_options((i == 0 ? s0 : i == 1 ? s1 : s2).path().string());
    o.threads = 1;
    o.shard_index = i;
    o.shard_count = 3;
    run_evaluation(o, default_method_registry());
  }
  EXPECT_EQ(read_pairs_csv(s0.file("pairs.csv")).records.size(), 4u);  // pairs 0 and 3 of 5
  const EvalReport m =
      merge_evaluations({s2.path().string(), s0.path().string(), s1.path().string()}, merged.path().string());
  EXPECT_TRUE(m.complete);
  EXPECT_EQ(m.pairs, 5u);
  EXPECT_EQ(comparable(read_json(merged.file("summary.json"))), comparable(read_json(single.file("summary.json"))));
  // The same records too (estimates and errors, not the timings).
  auto key = [](const std::string& dir) {
    std::map<std::pair<std::string, std::string>, std::pair<double, double>> k;
    for (const auto& r : read_pairs_csv(dir + "/pairs.csv").records) k[{r.id, r.method}] = {r.rte_m, r.rre_deg};
    return k;
  };
  EXPECT_EQ(key(merged.path().string()), key(single.path().string()));

  // Missing or repeated shards are refused.
  EXPECT_THROW(merge_evaluations({s0.path().string(), s1.path().string()}, merged.path().string()), Error);
  EXPECT_THROW(merge_evaluations({s0.path().string(), s0.path().string(), s1.path().string()}, merged.path().string()),
               Error);
  EXPECT_NO_THROW(merge_evaluations({s0.path().string(), s1.path().string()}, merged.path().string(), true));
  EXPECT_THROW(merge_evaluations({single.path().string(), s0.path().string()}, merged.path().string()), Error);
}

// A method that counts its calls and can be told to throw or decline, to watch the harness.
struct Probe {
  std::atomic<int> calls{0};
  int throw_on_call = -1;
};
class ProbeMethod final : public RegistrationMethod {
 public:
  ProbeMethod(Probe& p, geometry::PreprocessOptions po) : probe_(p), po_(po) {}
  std::string name() const override { return "probe"; }
  geometry::PreprocessOptions preprocessing() const override { return po_; }
  RegistrationResult register_pair(const PointCloud&, const PointCloud&) override {
    const int call = probe_.calls++;
    if (call == probe_.throw_on_call) throw Error("probe: planned failure");
    RegistrationResult r;
    r.valid = true;
    r.confidence = 1;
    return r;
  }

 private:
  Probe& probe_;
  geometry::PreprocessOptions po_;
};
MethodRegistry probe_registry(Probe& p) {
  MethodRegistry r = default_method_registry();
  r.add("probe", "Probe", [&p](MethodConfig& c) { return std::make_unique<ProbeMethod>(p, c.preprocess); });
  return r;
}

TEST(Evaluate, ResumeSkipsFinishedPairs) {
  test::TempDir out;
  Probe probe;
  EvalOptions o = base_options(out.path().string());
  o.methods = {"probe", "identity"};
  run_evaluation(o, probe_registry(probe));
  EXPECT_EQ(probe.calls, 5);
  const json first = comparable(read_json(out.file("summary.json")));

  // Rerun: nothing to do.
  const EvalReport again = run_evaluation(o, probe_registry(probe));
  EXPECT_EQ(probe.calls, 5);
  EXPECT_EQ(again.rows_resumed, 10u);
  EXPECT_EQ(again.rows_run, 0u);

  // An interrupted run: the last two rows lost, the row before cut in half. Resuming computes those three only.
  auto lines = csv_lines(out.file("pairs.csv"));
  ASSERT_EQ(lines.size(), 11u);
  std::string text;
  for (std::size_t i = 0; i + 3 < lines.size(); ++i) text += lines[i] + "\n";
  text += lines[lines.size() - 3].substr(0, 15);
  test::write_bytes(out.file("pairs.csv"), text);
  const EvalReport resumed = run_evaluation(o, probe_registry(probe));
  EXPECT_EQ(resumed.rows_resumed, 7u);
  EXPECT_EQ(resumed.rows_run, 3u);
  EXPECT_EQ(probe.calls, 5 + 1);  // lost: pair 3's identity row (the cut one) and both rows of pair 4
  EXPECT_EQ(read_pairs_csv(out.file("pairs.csv")).records.size(), 10u);
  EXPECT_EQ(comparable(read_json(out.file("summary.json"))), first);

  // A new title is presentation only: the run resumes and its reports are redrawn.
  EvalOptions titled = o;
  titled.title = "Mini dataset";
  EXPECT_EQ(run_evaluation(titled, probe_registry(probe)).rows_run, 0u);
  EXPECT_NE(test::read_bytes(out.file("table.md")).find("Mini dataset, 5 pairs"), std::string::npos);

  // Other options in the same folder: refused, unless --overwrite.
  EvalOptions other = o;
  other.preprocess.num_points = 2048;
  EXPECT_THROW(run_evaluation(other, probe_registry(probe)), Error);
  other.overwrite = true;
  EXPECT_EQ(run_evaluation(other, probe_registry(probe)).rows_run, 10u);
}

TEST(Evaluate, AFailingPairIsRecordedAndTheRunGoesOn) {
  // A copy of the dataset with one scan emptied and one holding a NaN: those pairs fail with their reason.
  test::TempDir data, out;
  fs::copy(mini().root(), data.path(), fs::copy_options::recursive);
  const fs::path velo = data.path() / "sequences" / "00" / "velodyne";
  test::write_bytes((velo / "000005.bin").string(), "");  // source of pair 5-? none; target of pair 3-5
  std::string nan_scan;
  for (float v : {1.f, 2.f, std::nanf(""), 0.f}) test::append_le(nan_scan, v);
  test::write_bytes((velo / "000000.bin").string(), nan_scan);  // source of pair 0-2

  Probe probe;
  probe.throw_on_call = 1;  // the method throws on its second pair
  EvalOptions o = base_options(out.path().string());
  o.data.root = data.path().string();
  o.methods = {"probe"};
  const EvalReport r = run_evaluation(o, probe_registry(probe));
  EXPECT_EQ(r.pairs, 5u);
  EXPECT_TRUE(r.complete);
  const auto recs = read_pairs_csv(out.file("pairs.csv")).records;
  ASSERT_EQ(recs.size(), 5u);
  std::map<std::string, PairRecord> by_id;
  for (const auto& rec : recs) by_id[rec.id] = rec;
  EXPECT_FALSE(by_id["00/000000-000002"].valid);
  EXPECT_NE(by_id["00/000000-000002"].error.find("reading the scans"), std::string::npos)
      << by_id["00/000000-000002"].error;
  EXPECT_NE(by_id["00/000000-000002"].error.find("000000.bin"), std::string::npos);
  EXPECT_FALSE(by_id["00/000003-000005"].valid);
  EXPECT_NE(by_id["00/000003-000005"].error.find("000005.bin"), std::string::npos) << by_id["00/000003-000005"].error;
  EXPECT_FALSE(by_id["00/000002-000004"].valid);  // the probe's second call
  EXPECT_EQ(by_id["00/000002-000004"].error, "probe: planned failure");
  EXPECT_TRUE(by_id["00/000001-000003"].valid);
  EXPECT_TRUE(by_id["00/000004-000006"].valid);
  EXPECT_EQ(r.summaries[0].failed, 3u);
  EXPECT_EQ(r.summaries[0].errors.pairs, 5u);  // failures count against recall
}

TEST(Evaluate, BadInputIsAClearError) {
  test::TempDir out;
  auto message = [&](EvalOptions o) {
    try {
      run_evaluation(o, default_method_registry());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EvalOptions o = base_options(out.path().string());
  o.methods = {"icp_p2pl", "sift"};
  EXPECT_NE(message(o).find("unknown method 'sift'"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.method_options["icp_p2pl.iterations"] = "3";
  EXPECT_NE(message(o).find("icp_p2pl.iterations"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.method_options["ransac.max_iterations"] = "3";  // ransac is not selected
  EXPECT_NE(message(o).find("not among `methods`"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.data.root = out.file("nowhere");
  EXPECT_NE(message(o).find("no such dataset folder"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.data.pairs_dir = out.path().string();  // no 00.txt in it
  EXPECT_NE(message(o).find("00.txt"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.data.sequences = "03";  // no such sequence
  EXPECT_NE(message(o).find("03"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.data.gap = 50;  // longer than the sequence: no pairs
  EXPECT_NE(message(o).find("no pairs"), std::string::npos) << message(o);
  o = base_options(out.path().string());
  o.data.dataset = "nuscenes";  // no tables under the root
  EXPECT_NE(message(o).find("v1.0-trainval"), std::string::npos) << message(o);
  EXPECT_THROW(parse_shard("3/3"), Error);
  EXPECT_THROW(parse_shard("1"), Error);
  EXPECT_THROW(parse_shard("a/b"), Error);
  EXPECT_EQ(parse_shard("2/5"), std::make_pair(2, 5));
}

TEST(Evaluate, KittiPairListsAndNuScenesLists) {
  // KITTI lists (frame numbers) and a nuScenes-style list (paths relative to the root, .pcd.bin scans).
  test::TempDir lists, nus, out1, out2;
  const Transform T = mini().poses[3].inverse() * mini().poses[1];  // T_3_1: frame 1 into frame 3
  io::write_pair_list(lists.file("00.txt"), {{"000001", "000003", T}});
  EvalOptions o = base_options(out1.path().string());
  o.data.pairs_dir = lists.path().string();
  const EvalReport k = run_evaluation(o, default_method_registry());
  ASSERT_EQ(k.pairs, 1u);
  EXPECT_EQ(read_pairs_csv(out1.file("pairs.csv")).records[0].id, "00/000001-000003");
  EXPECT_EQ(k.summaries[1].errors.successes, 1u);  // icp_p2pl

  fs::create_directories(nus.path() / "samples" / "LIDAR_TOP");
  for (int f : {1, 3}) {
    const PointCloud c = io::read_point_cloud(mini().root() + "/sequences/00/velodyne/" + io::frame_name(f) + ".bin");
    io::write_point_cloud((nus.path() / "samples" / "LIDAR_TOP" / ("scan" + std::to_string(f) + ".pcd.bin")).string(),
                          c);
  }
  io::write_pair_list(lists.file("val.txt"),
                      {{"samples/LIDAR_TOP/scan1.pcd.bin", "samples/LIDAR_TOP/scan3.pcd.bin", T}});
  EvalOptions n = base_options(out2.path().string());
  n.data.dataset = "nuscenes";
  n.data.root = nus.path().string();
  n.data.pairs_dir = lists.path().string();
  n.data.split = "val";
  const EvalReport r = run_evaluation(n, default_method_registry());
  ASSERT_EQ(r.pairs, 1u);
  EXPECT_EQ(read_pairs_csv(out2.file("pairs.csv")).records[0].id, "val/1");  // list stem / line
  EXPECT_EQ(r.summaries[1].errors.successes, 1u);
}

TEST(Evaluate, MinGapListsEverySpacingUpToTheGap) {
  // 7 frames: spacing 1 gives 6 pairs, spacing 2 gives 5, by hand; the option is recorded only when given.
  DatasetOptions d = base_options("").data;
  EXPECT_EQ(load_eval_pairs(d).size(), 5u);
  d.min_gap = 1;
  const auto pairs = load_eval_pairs(d);
  ASSERT_EQ(pairs.size(), 11u);
  EXPECT_EQ(pairs.front().id, "00/000000-000001");
  EXPECT_EQ(pairs.back().id, "00/000004-000006");
  test::TempDir out;
  EvalOptions o = base_options(out.path().string());
  o.methods = {"identity"};
  o.data.min_gap = 1;
  EXPECT_EQ(run_evaluation(o, default_method_registry()).pairs, 11u);
  EXPECT_EQ(read_json(out.file("options.json"))["dataset"]["min_gap"], 1);
}

// method_uses_model decides which methods get `--model` or the shipped model; a network method missing from it would
// silently run with random weights. Independent check: the methods that read a "model" setting are exactly those
// that fail on a missing checkpoint file; every other method refuses "model" as an unknown option.
TEST(Evaluate, MethodUsesModelNamesExactlyTheMethodsThatReadACheckpoint) {
  const MethodRegistry registry = default_method_registry();
  int network_methods = 0;
  for (const std::string& name : registry.names()) {
    MethodConfig c;
    c.settings = {{"model", "/nonexistent/hdmnet_model.pt"}};
    bool reads_checkpoint = false;
    try {
      (void)registry.create(name, c);
      ADD_FAILURE() << name << " was created from a checkpoint that does not exist";
    } catch (const FileError& e) {
      reads_checkpoint = std::string(e.what()).find("/nonexistent/hdmnet_model.pt") != std::string::npos;
    } catch (const Error&) {
      // "model" is not one of this method's options
    }
    EXPECT_EQ(method_uses_model(name), reads_checkpoint) << name;
    network_methods += reads_checkpoint;
  }
  EXPECT_GE(network_methods, 4);  // hdmnet, hdmnet_icp, hdmnet_icp_fast, hdmnet_robust
}

}  // namespace
}  // namespace hdmnet
