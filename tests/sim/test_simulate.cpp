// Whole simulated datasets: byte-identical across thread counts, read back by the KITTI and nuScenes readers
// with the simulator's exact ground truth, and refusing to overwrite a dataset.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/data/nuscenes_dataset.h"
#include "hdmnet/geometry/knn.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/sim/simulate.h"
#include "hdmnet/sim/world.h"
#include "test_util.h"

using namespace hdmnet;
using namespace hdmnet::sim;
namespace fs = std::filesystem;

namespace {

std::map<std::string, std::string> all_files(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = hdmnet::test::read_bytes(e.path().string());
  return files;
}

// FNV-1a over all files (names and bytes): one number that changes with any byte.
uint64_t dataset_hash(const std::map<std::string, std::string>& files) {
  uint64_t h = 1469598103934665603ull;
  for (const auto& [name, bytes] : files)
    for (const std::string* s : {&name, &bytes})
      for (unsigned char c : *s) h = (h ^ c) * 1099511628211ull;
  return h;
}

SimulateOptions small(const std::string& out) {
  SimulateOptions o;
  o.out_dir = out;
  o.sequences = {0, 3};
  o.frames = 3;
  o.seed = 7;
  o.scene = "mixed";
  o.world.margin_m = 60.0;
  o.world.content_radius_m = 80.0;
  return o;
}

// Median point-to-plane distance of the source points, moved by T, to the target (planes from 8 neighbours).
double median_point_to_plane(const PointCloud& source, const PointCloud& target, const Transform& T) {
  geometry::KdTree tree(target.xyz);
  std::vector<double> d;
  for (std::size_t i = 0; i < source.size(); i += 7) {
    const Eigen::Vector3f p = (T * source.xyz[i].cast<double>()).cast<float>();
    const geometry::Neighbors nb = tree.knn(p, 8);
    if (nb.sq_distances_m2.back() > 1.0f) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (uint32_t j : nb.indices) mean += target.xyz[j].cast<double>();
    mean /= static_cast<double>(nb.indices.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (uint32_t j : nb.indices) {
      const Eigen::Vector3d q = target.xyz[j].cast<double>() - mean;
      C += q * q.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    if (es.eigenvalues()(1) < 1e-6) continue;  // a line, not a plane
    d.push_back(std::abs(es.eigenvectors().col(0).dot(p.cast<double>() - mean)));
  }
  if (d.size() < 100) return 1e9;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

}  // namespace

TEST(Simulate, SameSeedGivesByteIdenticalFilesWhateverTheThreads) {
  hdmnet::test::TempDir a, b, c;
  SimulateOptions o = small(a.path().string());
  o.threads = 1;
  simulate_dataset(o);
  o.out_dir = b.path().string();
  o.threads = 3;
  simulate_dataset(o);
  const auto fa = all_files(a.path()), fb = all_files(b.path());
  ASSERT_EQ(fa.size(), 2u * 3u + 2u * 3u + 1u);  // scans, calib/times/poses per sequence, simulation.json
  for (const auto& [name, bytes] : fa) {
    ASSERT_TRUE(fb.count(name)) << name;
    EXPECT_TRUE(bytes == fb.at(name)) << name << " differs between 1 and 3 threads";
  }
  EXPECT_EQ(dataset_hash(fa), dataset_hash(fb));
  // Another seed, other data.
  o.out_dir = c.path().string();
  o.seed = 8;
  simulate_dataset(o);
  EXPECT_NE(dataset_hash(all_files(c.path())), dataset_hash(fa));
}

namespace {

// FNV-1a over a world's static mesh, its agents and the ego's poses over the drive: every number the world
// builder makes (the scans are then a function of the world, the sensor and Embree's ray casting).
uint64_t world_hash(const World& w) {
  uint64_t h = kFnv1aOffset;
  auto mesh = [&h](const TriangleMesh& m) {
    h = fnv1a(m.vertices.data(), m.vertices.size() * sizeof(m.vertices[0]), h);
    h = fnv1a(m.triangles.data(), m.triangles.size() * sizeof(m.triangles[0]), h);
    h = fnv1a(m.materials.data(), m.materials.size() * sizeof(m.materials[0]), h);
    h = fnv1a(m.albedo_scale.data(), m.albedo_scale.size() * sizeof(m.albedo_scale[0]), h);
  };
  mesh(w.static_mesh);
  for (const Agent& a : w.agents) {
    mesh(a.mesh);
    const double v[] = {a.lateral_m,
                        a.height_m,
                        a.s0_m,
                        a.speed_mps,
                        a.speed_wave_m,
                        a.speed_wave_period_s,
                        a.speed_wave_phase_rad,
                        static_cast<double>(a.direction),
                        a.follows_ego ? 1.0 : 0.0,
                        static_cast<double>(a.kind)};
    h = fnv1a(v, sizeof v, h);
  }
  for (double t = 0; t <= 2.0; t += 0.25) {
    const Eigen::Matrix4d T = w.ego_pose(t).matrix();
    h = fnv1a(T.data(), sizeof(double) * 16, h);
  }
  return h;
}

}  // namespace

TEST(Simulate, EverySceneTypeBuildsTheSameWorldAsWhenThisTestWasWritten) {
  // The world builder's output pinned per scene type (seed 11): a change to it that was meant to be a pure
  // refactoring keeps these. A change on purpose updates them from the failure's message (and makes datasets
  // simulated before differ from new ones of the same seed). The scans themselves are compared across thread
  // counts above; across CPUs, Embree's choice of instruction set may change the last bits of a hit.
  const std::map<std::string, uint64_t> expected = {{"urban", 9886850634032213664ull},
                                                    {"residential", 8705272047603743911ull},
                                                    {"highway", 3593507493471349595ull},
                                                    {"rural", 1908440944229018326ull},
                                                    {"town", 9035686964631356351ull}};
  for (const auto& [scene, hash] : expected) {
    WorldOptions o;
    o.type = parse_scene_type(scene);
    o.duration_s = 2.0;
    const World w = generate_world(o, 11);
    EXPECT_GT(w.static_mesh.num_triangles(), 10000u) << scene;
    EXPECT_EQ(world_hash(w), hash) << scene << ": the world changed (now " << world_hash(w) << "ull)";
  }
}

TEST(Simulate, KittiReaderGivesTheExactPosesAndPairsAlignStaticGeometry) {
  hdmnet::test::TempDir dir;
  SimulateOptions o;
  o.out_dir = dir.path().string();
  o.sequences = {5};
  o.frames = 12;
  o.seed = 3;
  o.scene = "urban";
  o.threads = 2;
  o.effects.motion_distortion = false;
  o.effects.moving_agents = false;
  o.effects.range_noise_m = 0.0;
  o.world.margin_m = 80.0;
  simulate_dataset(o);

  const KittiSequence seq = load_kitti_sequence(o.out_dir, 5);
  ASSERT_EQ(seq.num_frames(), 12u);
  EXPECT_TRUE(seq.T_cam0_velo.isApprox(default_kitti_calib().T_cam0_velo, 1e-12));
  // The poses are the simulator's exact sensor poses (at each sweep's middle), expressed through Tr.
  WorldOptions wo = o.world;
  wo.type = sequence_scene_type(o.scene, sequence_seed(o.seed, 5));
  wo.duration_s = 0.1 + 0.1 * 11 + 0.1 + 0.2;
  const World w = generate_world(wo, sequence_seed(o.seed, 5));
  const SensorModel sensor = hdl64e_kitti();
  const Transform T_w_0 = sensor_pose(w, sensor, 0.1);
  double travelled = 0.0;
  for (int f = 0; f < 12; ++f) {
    const Transform expected = T_w_0.inverse() * sensor_pose(w, sensor, 0.1 + 0.1 * f);
    EXPECT_LT((seq.T_velo0_velo(f).matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-9) << "frame " << f;
    travelled = expected.translation().norm();
  }

  const auto pairs = kitti_pairs_from_poses(o.out_dir, {5}, 10);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].id, "05/000000-000010");
  for (const auto& p : pairs) {
    const PointCloud src = io::read_point_cloud(p.source_path), dst = io::read_point_cloud(p.target_path);
    EXPECT_FALSE(src.has_ring());
    const double good = median_point_to_plane(src, dst, p.T_target_source);
    Transform off = p.T_target_source;
    off.translation() += Eigen::Vector3d(0.0, 0.3, 0.05);
    const double bad = median_point_to_plane(src, dst, off);
    EXPECT_LT(good, 0.01) << p.id << " (travelled " << travelled << " m)";
    EXPECT_GT(bad, 5.0 * good + 0.02) << p.id;
  }
}

TEST(Simulate, RefusesAnExistingDatasetUnlessOverwrite) {
  hdmnet::test::TempDir dir;
  SimulateOptions o = small(dir.path().string());
  o.sequences = {1};
  o.frames = 4;
  simulate_dataset(o);
  EXPECT_TRUE(holds_dataset(o.out_dir));
  o.frames = 2;
  try {
    simulate_dataset(o);
    FAIL() << "expected a refusal";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("`overwrite`"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(o.out_dir), std::string::npos) << e.what();
  }
  o.overwrite = true;
  simulate_dataset(o);
  // The old sequence was replaced, not mixed with the new one.
  EXPECT_EQ(load_kitti_sequence(o.out_dir, 1).num_frames(), 2u);
  EXPECT_FALSE(fs::exists(dir.path() / "sequences/01/velodyne/000003.bin"));
}

TEST(Simulate, AddingSequencesKeepsTheOthersAndDescribesEachWithItsOwnSeedAndScene) {
  hdmnet::test::TempDir dir;
  SimulateOptions o = small(dir.path().string());
  o.sequences = {1};
  o.frames = 2;
  simulate_dataset(o);
  SimulateOptions more = o;
  more.sequences = {4};
  more.seed = 8;
  more.scene = "rural";
  more.overwrite = true;
  simulate_dataset(more);
  EXPECT_EQ(load_kitti_sequence(o.out_dir, 1).num_frames(), 2u);  // untouched
  EXPECT_EQ(load_kitti_sequence(o.out_dir, 4).num_frames(), 2u);
  auto read_meta = [&] { return nlohmann::json::parse(std::ifstream(dir.path() / "simulation.json")); };
  const auto meta = read_meta();
  ASSERT_EQ(meta.at("sequences").size(), 2u);
  const auto &first = meta["sequences"][0], &second = meta["sequences"][1];
  EXPECT_EQ(first.at("sequence"), 1);
  EXPECT_EQ(first.at("seed"), 7);
  EXPECT_EQ(first.at("scene_option"), "mixed");
  EXPECT_EQ(second.at("sequence"), 4);
  EXPECT_EQ(second.at("seed"), 8);
  EXPECT_EQ(second.at("scene_option"), "rural");
  EXPECT_EQ(second.at("scene"), "rural");
  EXPECT_EQ(meta.at("seed"), 8);  // the top level: the latest run
  // Rewriting sequence 4 again replaces its entry rather than adding one.
  simulate_dataset(more);
  EXPECT_EQ(read_meta().at("sequences").size(), 2u);
  // An unreadable description stops the run before anything is removed, naming the file.
  std::ofstream(dir.path() / "simulation.json") << "{ not json";
  try {
    simulate_dataset(more);
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.json"), std::string::npos) << e.what();
  }
  EXPECT_EQ(load_kitti_sequence(o.out_dir, 4).num_frames(), 2u);
}

TEST(Simulate, AnOlderDescriptionLendsItsEntriesItsOwnSeedSceneAndFrames) {
  hdmnet::test::TempDir dir;
  SimulateOptions o = small(dir.path().string());
  o.sequences = {1, 2};
  o.frames = 2;
  simulate_dataset(o);
  // As written before entries carried their provenance: the run's seed, scene and frames at the top level only.
  auto meta = nlohmann::json::parse(std::ifstream(dir.path() / "simulation.json"));
  for (auto& e : meta["sequences"]) e.erase("seed"), e.erase("scene_option"), e.erase("frames");
  std::ofstream(dir.path() / "simulation.json") << meta.dump(2);
  fs::remove_all(dir.path() / "sequences/02");  // and sequence 2 removed by hand
  fs::remove(dir.path() / "poses/02.txt");
  SimulateOptions more = o;
  more.sequences = {4};
  more.seed = 8;
  more.frames = 3;
  more.overwrite = true;
  simulate_dataset(more);
  const auto now = nlohmann::json::parse(std::ifstream(dir.path() / "simulation.json"));
  ASSERT_EQ(now.at("sequences").size(), 2u);  // 1 and 4: the removed 2 is not described
  EXPECT_EQ(now["sequences"][0].at("sequence"), 1);
  EXPECT_EQ(now["sequences"][0].at("seed"), 7);
  EXPECT_EQ(now["sequences"][0].at("scene_option"), "mixed");
  EXPECT_EQ(now["sequences"][0].at("frames"), 2);
  EXPECT_EQ(now["sequences"][1].at("frames"), 3);
}

TEST(Simulate, RejectsInvalidOptions) {
  hdmnet::test::TempDir dir;
  SimulateOptions o = small(dir.path().string());
  o.sensor = "hdl64e";
  o.layout = DatasetLayout::kNuscenes;
  EXPECT_THROW(simulate_dataset(o), Error);
  o = small(dir.path().string());
  o.scene = "moon";
  EXPECT_THROW(simulate_dataset(o), Error);
  o = small(dir.path().string());
  o.frames = 0;
  EXPECT_THROW(simulate_dataset(o), Error);
  EXPECT_FALSE(holds_dataset(o.out_dir));  // nothing was written
}

TEST(Simulate, NuscenesLayoutRoundTripsThroughTheReader) {
  hdmnet::test::TempDir dir;
  SimulateOptions o;
  o.out_dir = dir.path().string();
  o.layout = DatasetLayout::kNuscenes;
  o.sensor = "hdl32e";
  o.sequences = {2, 4};
  o.frames = 4;  // key frames per scene
  o.seed = 11;
  o.scene = "residential";
  o.nuscenes_sweeps = true;
  o.threads = 2;
  o.world.margin_m = 60.0;
  o.world.content_radius_m = 80.0;
  simulate_dataset(o);

  const NuscenesDataset ds = load_nuscenes(o.out_dir, "v1.0-sim");
  ASSERT_EQ(ds.scenes.size(), 2u);
  const SensorModel sensor = hdl32e_nuscenes();
  for (std::size_t si = 0; si < 2; ++si) {
    const NuscenesScene& sc = ds.scenes[si];
    const int seq = o.sequences[si];
    EXPECT_EQ(sc.name, "scene-000" + std::to_string(seq));
    ASSERT_EQ(sc.key_frames.size(), 4u) << "only the key frames, not the 20 Hz sweeps";
    for (std::size_t k = 1; k < 4; ++k)
      EXPECT_EQ(sc.key_frames[k].timestamp_us - sc.key_frames[k - 1].timestamp_us, 500000);
    WorldOptions wo = o.world;
    wo.type = sequence_scene_type(o.scene, sequence_seed(o.seed, seq));
    wo.duration_s = 0.1 + 0.05 * 30 + 0.05 + 0.2;
    const World w = generate_world(wo, sequence_seed(o.seed, seq));
    for (std::size_t k = 0; k < 4; ++k) {
      const auto& f = sc.key_frames[k];
      EXPECT_EQ(f.filename.rfind("samples/LIDAR_TOP/", 0), 0u) << f.filename;
      const double t = 0.1 + 0.5 * static_cast<double>(k);
      EXPECT_LT((f.T_global_lidar().matrix() - sensor_pose(w, sensor, t).matrix()).cwiseAbs().maxCoeff(), 1e-6);
      const PointCloud c = io::read_point_cloud(f.path);
      ASSERT_TRUE(c.has_ring());
      EXPECT_GT(c.size(), 15000u);
      EXPECT_LE(*std::max_element(c.ring.begin(), c.ring.end()), 31);
      EXPECT_LE(*std::max_element(c.intensity.begin(), c.intensity.end()), 255.0f);
      EXPECT_GT(*std::max_element(c.intensity.begin(), c.intensity.end()), 1.0f);  // 0-255, not 0-1
    }
    // The pairs' ground truth is the simulator's relative pose.
    const auto pairs = nuscenes_pairs(ds, 2);
    ASSERT_EQ(pairs.size(), 4u);
    const auto& p = pairs[2 * si + 1];  // key frames 1 -> 3
    const Transform expected = sensor_pose(w, sensor, 1.6).inverse() * sensor_pose(w, sensor, 0.6);
    EXPECT_LT((p.T_target_source.matrix() - expected.matrix()).cwiseAbs().maxCoeff(), 1e-6) << p.id;
  }
  // The 20 Hz sweeps are on disk too (non-key frames).
  std::size_t sweeps = 0;
  for (const auto& e : fs::directory_iterator(dir.path() / "sweeps/LIDAR_TOP")) sweeps += e.is_regular_file();
  EXPECT_EQ(sweeps, 2u * 27u);
}
