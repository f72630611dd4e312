#include "hdmnet/sim/simulate.h"
#include "hdmnet/core/random.h"

#include <atomic>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "hdmnet/core/error.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/io/io.h"
#include "hdmnet/version.h"
#include "nuscenes_writer.h"

namespace hdmnet::sim {

namespace fs = std::filesystem;

namespace {

uint64_t splitmix(uint64_t x) { return splitmix64(x); }

void make_dirs(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw FileError(p.string(), "cannot create folder: " + ec.message());
}

void remove_path(const fs::path& p) {
  std::error_code ec;
  fs::remove_all(p, ec);
  if (ec) throw FileError(p.string(), "cannot remove (for `overwrite`): " + ec.message());
}

// The per-sequence entries of an earlier run's simulation.json in a KITTI-layout folder that this run adds sequences
// to (--overwrite), each with the seed and scene option that made it (files from before those fields: the file's own).
// Empty when there is no such file. Read before anything is removed, so that a bad file stops the run untouched.
std::map<int, nlohmann::json> earlier_sequence_entries(const fs::path& meta_path) {
  std::map<int, nlohmann::json> entries;
  if (!fs::exists(meta_path)) return entries;
  std::ifstream in(meta_path);
  nlohmann::json old;
  try {
    old = nlohmann::json::parse(in);
    for (auto e : old.at("sequences")) {
      const int sequence = e.at("sequence").get<int>();
      if (!fs::exists(meta_path.parent_path() / "poses" / (io::sequence_name(sequence) + ".txt"))) continue;  // removed
      if (!e.contains("seed")) e["seed"] = old.at("seed");
      if (!e.contains("scene_option")) e["scene_option"] = old.at("scene");
      if (!e.contains("frames")) e["frames"] = old.at("frames");
      entries[sequence] = e;
    }
  } catch (const nlohmann::json::exception& e) {
    throw FileError(
        meta_path.string(),
        std::string("cannot read the dataset's description, to keep its other sequences' entries: ") + e.what());
  }
  return entries;
}

// The sweeps of one sequence: reference times, output files, key frames.
struct SweepPlan {
  double t_ref_s = 0.0;
  std::string path;      // absolute
  std::string rel_path;  // nuScenes: relative to the root
  bool key_frame = true;
};

}  // namespace

DatasetLayout parse_layout(const std::string& name) {
  if (name == "kitti") return DatasetLayout::kKitti;
  if (name == "nuscenes") return DatasetLayout::kNuscenes;
  throw Error("unknown dataset layout '" + name + "' (expected kitti or nuscenes)");
}

const char* layout_name(DatasetLayout layout) { return layout == DatasetLayout::kKitti ? "kitti" : "nuscenes"; }

uint64_t sequence_seed(uint64_t master, int sequence) {
  return splitmix(splitmix(master) ^ (0x5E0ull << 40) ^ static_cast<uint64_t>(sequence));
}

uint64_t frame_seed(uint64_t seq_seed, int frame) {
  return splitmix(seq_seed ^ splitmix(0xF4A3ull + static_cast<uint64_t>(frame)));
}

SceneType sequence_scene_type(const std::string& scene, uint64_t seq_seed) {
  if (scene != "mixed") return parse_scene_type(scene);
  // Mostly streets with buildings, as KITTI odometry is (city, residential), some highway and country road.
  const double u = static_cast<double>(splitmix(seq_seed ^ 0x5CE7Eull) >> 11) * 0x1.0p-53;
  if (u < 0.35) return SceneType::kUrban;
  if (u < 0.70) return SceneType::kResidential;
  if (u < 0.82) return SceneType::kHighway;
  return SceneType::kRural;
}

io::KittiCalib default_kitti_calib() {
  // sequences/00/calib.txt of KITTI odometry (Geiger et al., CVPR 2012): camera projections and Tr.
  io::KittiCalib c;
  c.entries["P0"] = {
      7.188560000000e+02, 0, 6.071928000000e+02, 0, 0, 7.188560000000e+02, 1.852157000000e+02, 0, 0, 0, 1, 0};
  c.entries["P1"] = {7.188560000000e+02,
                     0,
                     6.071928000000e+02,
                     -3.861448000000e+02,
                     0,
                     7.188560000000e+02,
                     1.852157000000e+02,
                     0,
                     0,
                     0,
                     1,
                     0};
  c.entries["P2"] = {7.188560000000e+02,
                     0,
                     6.071928000000e+02,
                     4.538225000000e+01,
                     0,
                     7.188560000000e+02,
                     1.852157000000e+02,
                     -1.130887000000e-01,
                     0,
                     0,
                     1,
                     3.779761000000e-03};
  c.entries["P3"] = {7.188560000000e+02,
                     0,
                     6.071928000000e+02,
                     -3.372877000000e+02,
                     0,
                     7.188560000000e+02,
                     1.852157000000e+02,
                     2.369057000000e+00,
                     0,
                     0,
                     1,
                     4.915215000000e-03};
  const std::array<double, 12> tr = {4.276802385584e-04,  -9.999672484946e-01, -8.084491683471e-03,
                                     -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
                                     -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
                                     4.859485810390e-04,  -7.206933692422e-03, -2.921968648686e-01};
  // The published Tr is orthonormal to ~1e-9; project so that Tr^-1 is exact.
  c.T_cam0_velo = geometry::orthonormalized(geometry::transform_from_3x4(tr));
  c.entries["Tr"] = std::vector<double>(tr.begin(), tr.end());
  return c;
}

bool holds_dataset(const std::string& dir) {
  std::error_code ec;
  const fs::path d(dir);
  if (!fs::is_directory(d, ec)) return false;
  if (fs::exists(d / "sequences", ec) || fs::exists(d / "poses", ec) || fs::exists(d / "samples", ec)) return true;
  for (const auto& e : fs::directory_iterator(d, ec))
    if (e.is_directory() && e.path().filename().string().rfind("v1.0-", 0) == 0) return true;
  return false;
}

namespace {

// The options checked before anything is written; the sensor they name.
SensorModel checked_sensor(const SimulateOptions& o) {
  if (o.out_dir.empty()) throw Error("simulate: no output folder");
  if (o.sequences.empty()) throw Error("simulate: no sequences");
  if (o.frames < 1) throw Error("simulate: `frames` must be at least 1, got " + std::to_string(o.frames));
  for (int s : o.sequences)
    if (s < 0 || s > 9999) throw Error("simulate: sequence number " + std::to_string(s) + " out of range 0-9999");
  SensorModel sensor = sensor_by_name(o.sensor);
  sensor.validate();
  if (o.layout == DatasetLayout::kNuscenes && sensor.num_beams() != 32)
    throw Error("simulate: the nuScenes layout is written with the 32-beam sensor (`sensor` hdl32e), not " + o.sensor);
  if (o.layout == DatasetLayout::kNuscenes && o.nuscenes_version.rfind("v1.0-", 0) != 0)
    throw Error("simulate: the nuScenes version must start with v1.0- (got '" + o.nuscenes_version + "')");
  (void)sequence_scene_type(o.scene, 0);  // validates the scene name
  return sensor;
}

// An existing dataset is refused, or with --overwrite the sequences this run writes are removed from it; the
// sequences of earlier runs that stay (KITTI layout) are returned for the description.
std::map<int, nlohmann::json> clear_out_dir(const SimulateOptions& o, const fs::path& root,
                                            const std::string& meta_name) {
  std::map<int, nlohmann::json> kept_entries;
  if (holds_dataset(o.out_dir)) {
    if (!o.overwrite)
      throw Error(o.out_dir +
                  " already holds a dataset (sequences/, poses/, samples/ or v1.0-*); choose another "
                  "folder or pass `overwrite` to replace the sequences this run writes");
    if (o.layout == DatasetLayout::kKitti) {
      kept_entries = earlier_sequence_entries(root / meta_name);
      for (int s : o.sequences) kept_entries.erase(s);
      for (int s : o.sequences) {
        remove_path(root / "sequences" / io::sequence_name(s));
        remove_path(root / "poses" / (io::sequence_name(s) + ".txt"));
      }
    } else {
      remove_path(root / o.nuscenes_version);
      remove_path(root / "samples" / "LIDAR_TOP");
      remove_path(root / "sweeps" / "LIDAR_TOP");
    }
  }
  return kept_entries;
}

// Sweep times and files of every sequence, so that the progress total is known.
std::vector<std::vector<SweepPlan>> plan_sweeps(const SimulateOptions& o, const fs::path& root, double sweep) {
  std::vector<std::vector<SweepPlan>> plans;
  for (int seq : o.sequences) {
    std::vector<SweepPlan> plan;
    if (o.layout == DatasetLayout::kKitti) {
      const fs::path velo = root / "sequences" / io::sequence_name(seq) / "velodyne";
      make_dirs(velo);
      for (int f = 0; f < o.frames; ++f)
        plan.push_back({0.1 + 0.1 * f, (velo / (io::frame_name(f) + ".bin")).string(), "", true});
    } else {
      make_dirs(root / "samples" / "LIDAR_TOP");
      if (o.nuscenes_sweeps) make_dirs(root / "sweeps" / "LIDAR_TOP");
      // The LIDAR_TOP spins at 20 Hz; nuScenes annotates a key frame every 0.5 s (every 10th sweep).
      const int per_key = static_cast<int>(std::lround(0.5 / sweep));
      const int n = (o.frames - 1) * per_key + 1;
      for (int j = 0; j < n; ++j) {
        const bool key = j % per_key == 0;
        if (!key && !o.nuscenes_sweeps) continue;
        const double t = 0.1 + sweep * j;
        const int64_t ts = 1533151600000000ll + static_cast<int64_t>(seq) * 100000000ll + std::llround(t * 1e6);
        char name[160];
        std::snprintf(name, sizeof name, "%s/LIDAR_TOP/nsim-%04d__LIDAR_TOP__%lld.pcd.bin", key ? "samples" : "sweeps",
                      seq, static_cast<long long>(ts));
        plan.push_back({t, (root / name).string(), name, key});
      }
    }
    plans.push_back(std::move(plan));
  }

  return plans;
}

// The sweeps of one sequence, on `threads` threads, each written as it is done; returns each sweep's point count.
std::vector<double> scan_sequence(const SimulateOptions& o, const SensorModel& sensor, const World& world,
                                  uint64_t sseed, const std::vector<SweepPlan>& plan, int threads,
                                  const std::function<void()>& one_done) {
  ScanEffects effects = o.effects;
  draw_calibration_error(effects, sensor.num_beams(), o.calibration_error, splitmix(sseed ^ 0xCA11B4A7Eull));
  const RayCaster caster(world.static_mesh);
  std::vector<double> points(plan.size(), 0.0);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    while (!failed) {
      const std::size_t k = next.fetch_add(1);
      if (k >= plan.size()) return;
      try {
        const SweepPlan& sp = plan[k];
        ScanResult r =
            simulate_scan(world, caster, sensor, effects, sp.t_ref_s, frame_seed(sseed, static_cast<int>(k)));
        points[k] = static_cast<double>(r.cloud.size());
        if (o.layout == DatasetLayout::kKitti) {
          r.cloud.ring.clear();  // KITTI .bin: x y z reflectance
        } else {
          // nuScenes .pcd.bin: intensity 0-255, ring numbered from the lowest beam as the Velodyne driver does.
          for (auto& v : r.cloud.intensity) v *= 255.0f;
          for (auto& b : r.cloud.ring) b = static_cast<uint16_t>(sensor.num_beams() - 1 - b);
        }
        io::write_point_cloud(sp.path, r.cloud);
        one_done();
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);

  return points;
}

// KITTI layout: the sequence's poses, calib.txt and times.txt.
void write_kitti_sequence(const fs::path& root, int seq, const World& world, const SensorModel& sensor,
                          const std::vector<SweepPlan>& plan, const io::KittiCalib& calib) {
  // Poses in the cam0 convention of KITTI: P_i = Tr T_velo0_velo(i) Tr^-1, so that the reader's
  // T_velo(i) = Tr^-1 P_i Tr gives back the simulator's exact sensor poses (at each sweep's middle).
  const Transform T_w_velo0 = sensor_pose(world, sensor, plan.front().t_ref_s);
  std::vector<Transform> poses;
  std::string times;
  char buf[64];
  for (const auto& sp : plan) {
    const Transform T_velo0_velo = T_w_velo0.inverse() * sensor_pose(world, sensor, sp.t_ref_s);
    poses.push_back(calib.T_cam0_velo * T_velo0_velo * calib.T_cam0_velo.inverse());
    std::snprintf(buf, sizeof buf, "%.6e\n", sp.t_ref_s - plan.front().t_ref_s);
    times += buf;
  }
  make_dirs(root / "poses");
  io::write_kitti_poses((root / "poses" / (io::sequence_name(seq) + ".txt")).string(), poses);
  io::write_kitti_calib((root / "sequences" / io::sequence_name(seq) / "calib.txt").string(), calib);
  io::write_file_atomically((root / "sequences" / io::sequence_name(seq) / "times.txt").string(), times);
}

// nuScenes layout: the sequence as a scene of the tables.
detail::NuscenesScene nuscenes_scene(int seq, uint64_t seed, const World& world, const SensorModel& sensor,
                                     const std::vector<SweepPlan>& plan) {
  detail::NuscenesScene sc;
  char name[32];
  std::snprintf(name, sizeof name, "scene-%04d", seq);
  sc.name = name;
  sc.description =
      std::string("hdmnet simulation, ") + scene_type_name(world.type) + " scene, seed " + std::to_string(seed);
  std::snprintf(name, sizeof name, "nsim-%04d", seq);
  sc.log_name = name;
  sc.location = std::string("simulated-") + scene_type_name(world.type);
  sc.T_ego_lidar = sensor.T_ego_sensor;
  for (const auto& sp : plan) {
    detail::NuscenesSweep sw;
    sw.timestamp_us = 1533151600000000ll + static_cast<int64_t>(seq) * 100000000ll + std::llround(sp.t_ref_s * 1e6);
    sw.filename = sp.rel_path;
    sw.key_frame = sp.key_frame;
    sw.T_global_ego = world.ego_pose(sp.t_ref_s);
    sc.sweeps.push_back(std::move(sw));
  }
  return sc;
}

// The resolved run, beside the data (no timings or thread counts: the file is part of the reproducible output).
void write_description(const SimulateOptions& o, const SensorModel& sensor, const fs::path& root,
                       const std::string& meta_name, const SimulateSummary& summary,
                       std::map<int, nlohmann::json> kept_entries) {
  nlohmann::json meta;
  meta["generator"] = std::string("hdmnet ") + HDMNET_VERSION + " simulate";
  meta["layout"] = layout_name(o.layout);
  meta["seed"] = o.seed;
  meta["sensor"] = sensor_record(sensor);
  meta["frames"] = o.frames;
  meta["scene"] = o.scene;
  meta["effects"] = {{"motion_distortion", o.effects.motion_distortion}, {"deskewed", sensor.deskewed},
                     {"range_noise_m", o.effects.range_noise_m},         {"random_dropout", o.effects.random_dropout},
                     {"detection_range_m", o.effects.detection_range_m}, {"self_occlusion", o.effects.self_occlusion},
                     {"moving_agents", o.effects.moving_agents}};
  const CalibrationErrorSigmas& ce = o.calibration_error;
  if (ce.elevation_deg > 0.0 || ce.azimuth_deg > 0.0 || ce.range_m > 0.0)
    meta["effects"]["beam_calibration_error"] = {{"elevation_sigma_deg", ce.elevation_deg},
                                                 {"azimuth_sigma_deg", ce.azimuth_deg},
                                                 {"range_sigma_m", ce.range_m}};
  meta["world"] = {{"content_radius_m", o.world.content_radius_m}, {"density_scale", o.world.density_scale}};
  // Every sequence in the folder, in order: this run's, and those an earlier run wrote (a dataset grown by adding
  // sequences with --overwrite); each says which seed and scene option made it, as the top level says for this run.
  std::map<int, nlohmann::json> entries = std::move(kept_entries);
  for (const auto& ss : summary.sequences)
    entries[ss.sequence] = {{"sequence", ss.sequence},
                            {"scene", scene_type_name(ss.scene)},
                            {"scans", ss.scans},
                            {"path_length_m", ss.path_length_m},
                            {"mean_points", ss.mean_points},
                            {"triangles", ss.triangles},
                            {"seed", o.seed},
                            {"scene_option", o.scene},
                            {"frames", o.frames}};
  for (auto& [sequence, entry] : entries) meta["sequences"].push_back(std::move(entry));
  io::write_file_atomically((root / meta_name).string(), meta.dump(2) + "\n");
}

}  // namespace

SimulateSummary simulate_dataset(const SimulateOptions& o,
                                 const std::function<void(std::size_t, std::size_t)>& progress) {
  const SensorModel sensor = checked_sensor(o);
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const fs::path root(o.out_dir);
  const std::string meta_name =
      o.layout == DatasetLayout::kKitti ? "simulation.json" : "simulation_" + o.nuscenes_version + ".json";
  std::map<int, nlohmann::json> kept_entries = clear_out_dir(o, root, meta_name);
  make_dirs(root);
  const io::KittiCalib calib = o.calib_path.empty() ? default_kitti_calib() : io::read_kitti_calib(o.calib_path);
  const double sweep = sensor.sweep_duration_s();
  const std::vector<std::vector<SweepPlan>> plans = plan_sweeps(o, root, sweep);
  std::size_t total = 0, done = 0;
  for (const auto& plan : plans) total += plan.size();
  std::mutex progress_mutex;
  const std::function<void()> one_done = [&] {
    std::lock_guard<std::mutex> lock(progress_mutex);
    ++done;
    if (progress) progress(done, total);
  };

  SimulateSummary summary;
  std::vector<detail::NuscenesScene> nu_scenes;
  for (std::size_t si = 0; si < o.sequences.size(); ++si) {
    const int seq = o.sequences[si];
    const uint64_t sseed = sequence_seed(o.seed, seq);
    const std::vector<SweepPlan>& plan = plans[si];
    WorldOptions wo = o.world;
    wo.type = sequence_scene_type(o.scene, sseed);
    wo.duration_s = plan.back().t_ref_s + sweep + 0.2;
    const World world = generate_world(wo, sseed);
    const std::vector<double> points = scan_sequence(o, sensor, world, sseed, plan, threads, one_done);

    SequenceSummary ss;
    ss.sequence = seq;
    ss.scene = world.type;
    ss.scans = static_cast<int>(plan.size());
    ss.triangles = world.static_mesh.num_triangles();
    ss.path_length_m = world.drive.s_at(plan.back().t_ref_s) - world.drive.s_at(plan.front().t_ref_s);
    double sum = 0;
    for (double p : points) sum += p;
    ss.mean_points = sum / static_cast<double>(points.size());
    summary.sequences.push_back(ss);
    summary.scans += plan.size();

    if (o.layout == DatasetLayout::kKitti)
      write_kitti_sequence(root, seq, world, sensor, plan, calib);
    else
      nu_scenes.push_back(nuscenes_scene(seq, o.seed, world, sensor, plan));
  }
  if (o.layout == DatasetLayout::kNuscenes)
    detail::write_nuscenes_tables(o.out_dir, o.nuscenes_version, o.seed, nu_scenes);
  write_description(o, sensor, root, meta_name, summary, std::move(kept_entries));
  return summary;
}

}  // namespace hdmnet::sim
