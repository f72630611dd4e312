// hdmnet simulate: write a simulated dataset in the KITTI odometry (or nuScenes) layout; optionally compare its
// scans with real ones (the realism statistics of docs/design/realism.md) and draw them side by side.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli_util.h"
#include "commands.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/progress.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/sim/bev.h"
#include "hdmnet/sim/realism.h"
#include "hdmnet/sim/simulate.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

namespace {

struct SimArgs {
  std::string out, sequences = "00", sensor = "hdl64e", scene = "mixed", layout = "kitti", calib;
  std::string nuscenes_version = "v1.0-sim";
  int frames = 200, threads = 1;
  uint64_t seed = 7;
  bool overwrite = false, no_distortion = false, no_agents = false, nuscenes_sweeps = false;
  double range_noise_m = 0.02, density = 1.0;
  sim::CalibrationErrorSigmas calibration_error;
  // Realism comparison.
  std::string compare_real, real_sequences = "00", bev_png;
  bool compare_only = false;
  int compare_frames = 11;
  double compare_min_range_m = 0.0;
};

// Up to `n` scans of a KITTI-layout dataset, spread evenly over its sequences' frames.
std::vector<std::string> pick_scans(const std::string& root, const std::vector<int>& sequences, int n) {
  std::vector<std::string> all;
  for (int s : sequences) {
    const KittiSequence seq = load_kitti_sequence(root, s);
    for (std::size_t f = 0; f < seq.num_frames(); ++f) all.push_back(seq.scan_path(static_cast<int>(f)));
  }
  if (static_cast<int>(all.size()) <= n) return all;
  std::vector<std::string> out;
  for (int k = 0; k < n; ++k)
    out.push_back(all[static_cast<std::size_t>(k) * all.size() / static_cast<std::size_t>(n)]);
  return out;
}

int compare(const SimArgs& a) {
  const sim::SensorModel sensor = sim::sensor_by_name(a.sensor);
  sim::RealismOptions ro;
  ro.num_beams = sensor.num_beams();
  ro.ground_z_max_m = -(sensor.T_ego_sensor.translation().z() - 0.33);
  ro.min_range_m = a.compare_min_range_m;
  auto stats_of = [&](const std::vector<std::string>& paths) {
    std::vector<sim::ScanStats> v;
    for (const auto& p : paths)
      v.push_back(sim::compute_scan_stats(io::read_point_cloud(p), sensor.elevations_deg, ro));
    return v;
  };
  const auto sim_paths = pick_scans(a.out, io::parse_sequence_list(a.sequences), a.compare_frames);
  const auto real_paths = pick_scans(a.compare_real, io::parse_sequence_list(a.real_sequences), a.compare_frames);
  const sim::ScanStats s = sim::mean_stats(stats_of(sim_paths)), r = sim::mean_stats(stats_of(real_paths));
  std::printf("Realism: %zu simulated scans of %s (sequences %s) vs %zu real scans of %s (sequences %s)\n\n%s",
              sim_paths.size(), a.out.c_str(), a.sequences.c_str(), real_paths.size(), a.compare_real.c_str(),
              a.real_sequences.c_str(), sim::format_realism_report(s, "simulated", r, "real", ro).c_str());
  if (!a.bev_png.empty()) {
    const PointCloud sc = io::read_point_cloud(sim_paths.front()), rc = io::read_point_cloud(real_paths.front());
    sim::write_bev_png(a.bev_png, {{"simulated " + fs::path(sim_paths.front()).filename().string(), &sc},
                                   {"real " + fs::path(real_paths.front()).filename().string(), &rc}});
    std::printf("\nbird's-eye view: %s\n", a.bev_png.c_str());
  }
  return 0;
}

// The scanner's effects and the world's density.
void add_effect_options(CLI::App* sub, SimArgs& a) {
  sub->add_flag(
      "--no-motion-distortion", a.no_distortion,
      "Fire the whole sweep from its middle pose (a snapshot; a deskewed sensor still fires from a moving one)");
  sub->add_flag("--no-moving-objects", a.no_agents, "Leave out moving cars and pedestrians");
  sub->add_option("--range-noise", a.range_noise_m, "Range noise standard deviation in metres")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--beam-elevation-error", a.calibration_error.elevation_deg,
                  "Standard deviation (degrees) of each beam's elevation error: the unit's calibration error, one "
                  "draw per sequence")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--beam-azimuth-error", a.calibration_error.azimuth_deg,
                  "Standard deviation (degrees) of each beam's azimuth error, one draw per sequence")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--beam-range-error", a.calibration_error.range_m,
                  "Standard deviation (metres) of each beam's range offset, one draw per sequence")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--density", a.density, "Scale of the number of roadside objects and agents")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
}

void add_compare_options(CLI::App* sub, SimArgs& a) {
  sub->add_option("--compare-real", a.compare_real,
                  "After simulating, print realism statistics of the simulated scans next to the real KITTI-layout "
                  "dataset at this root");
  sub->add_option("--real-sequences", a.real_sequences, "Sequences of the real dataset to compare with")
      ->capture_default_str();
  sub->add_option("--compare-min-range", a.compare_min_range_m,
                  "Leave out points closer than this (metres) on both sides: files with a point for every ray")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--compare-frames", a.compare_frames, "Scans of each side to compare")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_flag("--compare-only", a.compare_only, "Do not simulate: compare the dataset already at --out");
  sub->add_option("--bev", a.bev_png, "With --compare-real: write a bird's-eye PNG of a simulated and a real scan");
}

sim::SimulateOptions simulate_options(const SimArgs& a) {
  sim::SimulateOptions o;
  o.out_dir = a.out;
  o.sequences = io::parse_sequence_list(a.sequences);
  o.frames = a.frames;
  o.seed = a.seed;
  o.sensor = a.sensor;
  o.scene = a.scene;
  o.threads = a.threads;
  o.layout = sim::parse_layout(a.layout);
  o.overwrite = a.overwrite;
  o.effects.motion_distortion = !a.no_distortion;
  o.effects.moving_agents = !a.no_agents;
  o.effects.range_noise_m = a.range_noise_m;
  o.calibration_error = a.calibration_error;
  o.world.density_scale = a.density;
  o.calib_path = a.calib;
  o.nuscenes_version = a.nuscenes_version;
  o.nuscenes_sweeps = a.nuscenes_sweeps;
  return o;
}

// Simulates with a progress bar, then a line per sequence and the total.
void run_simulate(const SimArgs& a) {
  const auto t0 = SteadyClock::now();
  std::unique_ptr<ProgressBar> bar;
  const auto summary = sim::simulate_dataset(simulate_options(a), [&](std::size_t done, std::size_t total) {
    if (!bar) bar = std::make_unique<ProgressBar>("simulate", total);
    bar->update(done);
  });
  if (bar) bar->finish();
  const double dt = seconds_since(t0);
  for (const auto& s : summary.sequences)
    std::printf("sequence %s: %-11s %4d scans, %7.1f m driven, %6.0f points/scan, %zu triangles\n",
                io::sequence_name(s.sequence).c_str(), sim::scene_type_name(s.scene), s.scans, s.path_length_m,
                s.mean_points, s.triangles);
  std::printf("wrote %zu scans (%s layout) to %s in %.1f s (%.3f s/scan)\n", summary.scans, a.layout.c_str(),
              a.out.c_str(), dt, dt / static_cast<double>(std::max<std::size_t>(1, summary.scans)));
}

}  // namespace

Command add_simulate_command(CLI::App& app) {
  auto a = std::make_shared<SimArgs>();
  CLI::App* sub = app.add_subcommand("simulate",
                                     "Simulate LiDAR scans of procedural outdoor scenes into a KITTI- "
                                     "(or nuScenes-) layout dataset");
  sub->add_option("--out", a->out, "Output folder (refused when it already holds a dataset, unless --overwrite)")
      ->required();
  sub->add_option("--sequences", a->sequences, "Sequences: a range 00-10 or a list 08,09,10")->capture_default_str();
  sub->add_option("--frames", a->frames, "Scans per sequence (nuScenes layout: key frames per scene)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--seed", a->seed, "Master seed: the same seed and flags give byte-identical files")
      ->capture_default_str();
  sub->add_option("--sensor", a->sensor,
                  "A built-in sensor profile: hdl64e (KITTI), hdl32e (nuScenes; the default of --layout nuscenes), "
                  "vlp16, vlp32c, os1-64, os1-128; or a profile file, FILE.json (sensors/ has the built-in ones)")
      ->capture_default_str();
  sub->add_option("--scene", a->scene, "urban, residential, highway, rural, town or mixed (one per sequence)")
      ->capture_default_str();
  sub->add_option("--threads", a->threads, "Worker threads (0: all cores); the output does not depend on it")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--layout", a->layout, "kitti or nuscenes")->capture_default_str();
  sub->add_flag("--overwrite", a->overwrite, "Replace the sequences (or nuScenes tables) this run writes");
  add_effect_options(sub, *a);
  sub->add_option("--calib", a->calib, "calib.txt whose Tr (velodyne -> cam0) the poses use (default: KITTI 00's)");
  sub->add_option("--nuscenes-version", a->nuscenes_version, "Folder name of the nuScenes tables")
      ->capture_default_str();
  sub->add_flag("--nuscenes-sweeps", a->nuscenes_sweeps, "Also write the 20 Hz non-key-frame sweeps");
  add_compare_options(sub, *a);

  return {sub, [a, sub] {
            if (a->layout == "nuscenes" && sub->count("--sensor") == 0) a->sensor = "hdl32e";
            if (!a->compare_real.empty() && a->layout != "kitti")
              throw Error("--compare-real compares KITTI-layout datasets; use it with --layout kitti");
            if (!a->compare_only) run_simulate(*a);
            if (!a->compare_real.empty()) return compare(*a);
            if (a->compare_only) throw Error("--compare-only needs --compare-real REAL_ROOT");
            return 0;
          }};
}

}  // namespace hdmnet::cli
