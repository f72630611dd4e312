// The nuScenes reader on hand-written tables (record order shuffled, other sensors and sweeps mixed in), its
// errors, and the public HRegNet nuScenes list format.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hdmnet/core/error.h"
#include "hdmnet/data/dataset.h"
#include "hdmnet/data/nuscenes_dataset.h"
#include "hdmnet/io/kitti.h"
#include "test_util.h"

using namespace hdmnet;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json quat_yaw(double yaw) { return json::array({std::cos(yaw / 2), 0.0, 0.0, std::sin(yaw / 2)}); }

Transform pose(double x, double y, double z, double yaw) {
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

struct Tables {
  json sensor, calibrated, scene, sample, sample_data, ego_pose;
};

// One scene, samples a1 -> a2 -> a3 (stored out of order), LIDAR_TOP key frames, one LIDAR_TOP sweep and a
// camera key frame that must be ignored.
Tables make_tables() {
  Tables t;
  t.sensor = json::array({{{"token", "s_cam"}, {"channel", "CAM_FRONT"}, {"modality", "camera"}},
                          {{"token", "s_lidar"}, {"channel", "LIDAR_TOP"}, {"modality", "lidar"}}});
  t.calibrated = json::array({{{"token", "cs_c"},
                               {"sensor_token", "s_cam"},
                               {"translation", {1.7, 0.0, 1.5}},
                               {"rotation", quat_yaw(0.0)},
                               {"camera_intrinsic", json::array()}},
                              {{"token", "cs_l"},
                               {"sensor_token", "s_lidar"},
                               {"translation", {0.94, 0.0, 1.84}},
                               {"rotation", quat_yaw(-M_PI / 2)},
                               {"camera_intrinsic", json::array()}}});
  t.scene = json::array({{{"token", "sc1"},
                          {"name", "scene-0061"},
                          {"description", "test"},
                          {"log_token", "l1"},
                          {"nbr_samples", 3},
                          {"first_sample_token", "a1"},
                          {"last_sample_token", "a3"}}});
  t.sample =
      json::array({{{"token", "a2"}, {"timestamp", 1500000}, {"prev", "a1"}, {"next", "a3"}, {"scene_token", "sc1"}},
                   {{"token", "a3"}, {"timestamp", 2000000}, {"prev", "a2"}, {"next", ""}, {"scene_token", "sc1"}},
                   {{"token", "a1"}, {"timestamp", 1000000}, {"prev", ""}, {"next", "a2"}, {"scene_token", "sc1"}}});
  auto sd = [](const std::string& tok, const std::string& sample, const std::string& ep, const std::string& cs,
               int64_t ts, bool key, const std::string& file) {
    return json{{"token", tok},    {"sample_token", sample}, {"ego_pose_token", ep}, {"calibrated_sensor_token", cs},
                {"timestamp", ts}, {"fileformat", "pcd"},    {"is_key_frame", key},  {"height", 0},
                {"width", 0},      {"filename", file},       {"prev", ""},           {"next", ""}};
  };
  t.sample_data =
      json::array({sd("d3", "a3", "e3", "cs_l", 2000000, true, "samples/LIDAR_TOP/n__LIDAR_TOP__2000000.pcd.bin"),
                   sd("c1", "a1", "ec", "cs_c", 1000010, true, "samples/CAM_FRONT/n__CAM_FRONT__1000010.jpg"),
                   sd("d1", "a1", "e1", "cs_l", 1000000, true, "samples/LIDAR_TOP/n__LIDAR_TOP__1000000.pcd.bin"),
                   sd("w1", "a2", "ew", "cs_l", 1250000, false, "sweeps/LIDAR_TOP/n__LIDAR_TOP__1250000.pcd.bin"),
                   sd("d2", "a2", "e2", "cs_l", 1500000, true, "samples/LIDAR_TOP/n__LIDAR_TOP__1500000.pcd.bin")});
  auto ep = [](const std::string& tok, int64_t ts, double x, double y, double yaw) {
    return json{{"token", tok}, {"timestamp", ts}, {"translation", {x, y, 0.0}}, {"rotation", quat_yaw(yaw)}};
  };
  t.ego_pose = json::array({ep("e1", 1000000, 400.0, 1100.0, 0.1), ep("ec", 1000010, 400.1, 1100.0, 0.1),
                            ep("ew", 1250000, 402.0, 1100.3, 0.15), ep("e2", 1500000, 404.0, 1100.8, 0.2),
                            ep("e3", 2000000, 408.0, 1102.0, 0.3)});
  return t;
}

void write_tables(const fs::path& root, const Tables& t) {
  fs::create_directories(root / "v1.0-mini");
  const std::pair<const char*, const json*> files[] = {
      {"sensor", &t.sensor}, {"calibrated_sensor", &t.calibrated}, {"scene", &t.scene},
      {"sample", &t.sample}, {"sample_data", &t.sample_data},      {"ego_pose", &t.ego_pose}};
  for (const auto& [name, j] : files)
    hdmnet::test::write_bytes((root / "v1.0-mini" / (std::string(name) + ".json")).string(), j->dump(2));
  for (const auto& r : t.sample_data) {
    if (!r.contains("filename")) continue;
    const fs::path p = root / r.at("filename").get<std::string>();
    fs::create_directories(p.parent_path());
    hdmnet::test::write_bytes(p.string(), std::string(40, '\0'));
  }
}

template <typename F>
std::string error_of(F&& f) {
  return hdmnet::test::error_message(std::forward<F>(f));
}

}  // namespace

TEST(NuscenesDataset, ReadsKeyFramesInSampleChainOrderWithTheirPoses) {
  hdmnet::test::TempDir dir;
  write_tables(dir.path(), make_tables());
  const NuscenesDataset ds = load_nuscenes(dir.path().string(), "v1.0-mini");
  ASSERT_EQ(ds.scenes.size(), 1u);
  const NuscenesScene& sc = ds.scenes[0];
  EXPECT_EQ(sc.name, "scene-0061");
  ASSERT_EQ(sc.key_frames.size(), 3u);  // no camera, no sweep
  EXPECT_EQ(sc.key_frames[0].sample_data_token, "d1");
  EXPECT_EQ(sc.key_frames[1].sample_data_token, "d2");
  EXPECT_EQ(sc.key_frames[2].sample_data_token, "d3");
  EXPECT_EQ(sc.key_frames[1].timestamp_us, 1500000);
  EXPECT_EQ(sc.key_frames[0].path, (dir.path() / "samples/LIDAR_TOP/n__LIDAR_TOP__1000000.pcd.bin").string());

  // Ground truth by hand: lidar -> ego -> global for each, then relative.
  const Transform C = pose(0.94, 0.0, 1.84, -M_PI / 2);
  const Transform E1 = pose(400.0, 1100.0, 0.0, 0.1), E3 = pose(408.0, 1102.0, 0.0, 0.3);
  const Eigen::Matrix4d expected = (E3 * C).inverse().matrix() * (E1 * C).matrix();
  const auto pairs = nuscenes_pairs(ds, 2);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].id, "scene-0061/0-2");
  EXPECT_LT((pairs[0].T_target_source.matrix() - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(nuscenes_pairs(ds, 1).size(), 2u);
  // A point fixed in the world maps between the two lidar frames.
  const Eigen::Vector3d world(420.0, 1105.0, 0.5);
  const Eigen::Vector3d in_src = (E1 * C).inverse() * world, in_dst = (E3 * C).inverse() * world;
  EXPECT_LT((pairs[0].T_target_source * in_src - in_dst).norm(), 1e-9);

  DatasetSpec spec;
  spec.format = DatasetFormat::kNuscenes;
  spec.root = dir.path().string();
  spec.nuscenes_version = "v1.0-mini";
  EXPECT_EQ(load_scan_pairs(spec).size(), 1u);
}

TEST(NuscenesDataset, BadTablesAreClearErrors) {
  hdmnet::test::TempDir dir;
  const fs::path root = dir.path();
  const std::string r = root.string();
  EXPECT_NE(error_of([&] { load_nuscenes(r, "v1.0-mini"); }).find("v1.0-mini"), std::string::npos);

  write_tables(root, make_tables());
  fs::remove(root / "v1.0-mini/sample.json");
  std::string e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("sample.json"), std::string::npos) << e;

  write_tables(root, make_tables());
  hdmnet::test::write_bytes((root / "v1.0-mini/sample_data.json").string(),
                            "[\n{\"token\": \"d1\",\n\"is_key_frame\": tru\n}\n]\n");
  e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("sample_data.json:3"), std::string::npos) << e;

  Tables t = make_tables();
  t.sample_data[2].erase("filename");
  write_tables(root, t);
  e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("filename"), std::string::npos) << e;
  EXPECT_NE(e.find("d1"), std::string::npos) << e;

  t = make_tables();
  t.sample_data.erase(4);  // the LIDAR_TOP key frame of a2
  write_tables(root, t);
  fs::remove(root / "samples/LIDAR_TOP/n__LIDAR_TOP__1500000.pcd.bin");
  e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("a2"), std::string::npos) << e;
  EXPECT_NE(e.find("LIDAR_TOP key frame"), std::string::npos) << e;

  t = make_tables();
  t.ego_pose[0]["rotation"] = json::array({1.0, 0.5, 0.0, 0.0});
  write_tables(root, t);
  e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("unit quaternion"), std::string::npos) << e;

  t = make_tables();
  t.sample[2]["next"] = "a9";
  write_tables(root, t);
  e = error_of([&] { load_nuscenes(r, "v1.0-mini"); });
  EXPECT_NE(e.find("a9"), std::string::npos) << e;

  write_tables(root, make_tables());
  fs::remove(root / "samples/LIDAR_TOP/n__LIDAR_TOP__2000000.pcd.bin");
  const NuscenesDataset ds = load_nuscenes(r, "v1.0-mini");
  e = error_of([&] { nuscenes_pairs(ds, 2); });
  EXPECT_NE(e.find("n__LIDAR_TOP__2000000.pcd.bin"), std::string::npos) << e;
}

TEST(NuscenesDataset, ReadsThePublicHRegNetListFormat) {
  HDMNET_REQUIRE_SHARED(shared);
  const std::string list = shared + "/data/hregnet_lists/nuscenes/test.txt";
  const auto entries = io::read_pair_list(list);
  ASSERT_EQ(entries.size(), 5708u);
  for (const auto& e : entries) ASSERT_EQ(e.source.rfind("samples/LIDAR_TOP/", 0), 0u) << e.source;

  // A root holding the scans of the list's first three lines.
  hdmnet::test::TempDir dir;
  std::ifstream in(list);
  std::string lines, line;
  for (int k = 0; k < 3 && std::getline(in, line); ++k) lines += line + "\n";
  const std::string small = dir.file("test3.txt");
  hdmnet::test::write_bytes(small, lines);
  for (int k = 0; k < 3; ++k)
    for (const auto* p : {&entries[k].source, &entries[k].target}) {
      fs::create_directories((dir.path() / *p).parent_path());
      hdmnet::test::write_bytes((dir.path() / *p).string(), std::string(20, '\0'));
    }
  const auto pairs = nuscenes_pairs_from_list(dir.path().string(), small);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0].id, "test3/1");
  EXPECT_EQ(pairs[1].source_path, (dir.path() / entries[1].source).string());
  EXPECT_TRUE(pairs[2].T_target_source.isApprox(entries[2].T_target_source, 1e-12));
  // The real list names scans this root lacks: line 4 is the first.
  const std::string e = error_of([&] { nuscenes_pairs_from_list(dir.path().string(), list); });
  EXPECT_NE(e.find("test.txt:4"), std::string::npos) << e;
}
