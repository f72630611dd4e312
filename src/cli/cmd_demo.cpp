// hdmnet demo: what the project does, in a minute and without any dataset. Simulates a KITTI-like pair (or takes
// the user's scans, or a real KITTI pair), registers it with HDMNet and the classical baselines, prints a small
// Table-1-style table and writes pictures into a folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <thread>

#include "cli_util.h"
#include "commands.h"
#include "figures.h"
#include "hdmnet/core/error.h"
#include "hdmnet/core/timing.h"
#include "hdmnet/data/kitti_dataset.h"
#include "hdmnet/geometry/metrics.h"
#include "hdmnet/geometry/preprocess.h"
#include "hdmnet/io/atomic_file.h"
#include "hdmnet/io/io.h"
#include "hdmnet/io/kitti.h"
#include "hdmnet/io/transform_io.h"
#include "hdmnet/methods/default_registry.h"
#include "hdmnet/model/hdmnet_registration.h"
#include "hdmnet/model/runtime.h"
#include "hdmnet/sim/raycaster.h"
#include "hdmnet/sim/scan.h"
#include "hdmnet/sim/sensor.h"
#include "hdmnet/sim/world.h"

namespace hdmnet::cli {

namespace fs = std::filesystem;

namespace {

struct DemoArgs {
  std::string out = "hdmnet_demo";
  std::string model;
  std::string methods = "hdmnet_icp,icp_p2p,icp_p2pl,fgr,ransac";
  uint64_t seed = 7;
  std::string scene = "urban";
  double distance_m = 8.0;
  int threads = 0;
  std::string source, target, gt;
  bool real = false;
  std::string kitti_root, pairs_dir;
  int sequence = 0;
  int pair = -1;
};

struct DemoPair {
  PointCloud source, target;
  std::optional<Transform> T_gt;
  std::string what;
};

// A simulated KITTI-like pair: the HDL-64E on the KITTI car driving through a procedural scene, two sweeps about
// `distance_m` apart along the route, ground truth from the simulated sensor poses (exact).
DemoPair simulated_pair(const DemoArgs& a) {
  sim::WorldOptions wo;
  wo.type = sim::parse_scene_type(a.scene);
  wo.duration_s = 20.0;
  const sim::World world = sim::generate_world(wo, a.seed);
  const sim::SensorModel sensor = sim::hdl64e_kitti();
  // The first stretch where the car covers distance_m within 3 s (KITTI's pairs are 10 frames = 1 s apart at
  // up to ~15 m/s), in steps of 50 ms; the car may start at rest or stop at lights. Falls back to the longest gap
  // seen.
  double best_t1 = 1.0, best_t2 = 2.0, best_d = -1;
  for (double t1 = 1.0; t1 + 0.2 < wo.duration_s - 1.0 && best_d < a.distance_m; t1 += 0.5) {
    const Eigen::Vector3d p1 = sim::sensor_pose(world, sensor, t1).translation();
    for (double t2 = t1 + 0.05; t2 <= std::min(t1 + 3.0, wo.duration_s - 1.0); t2 += 0.05) {
      const double d = (sim::sensor_pose(world, sensor, t2).translation() - p1).norm();
      if (d > best_d) best_t1 = t1, best_t2 = t2, best_d = d;
      if (d >= a.distance_m) break;
    }
  }
  const sim::RayCaster caster(world.static_mesh);
  const sim::ScanEffects effects;
  sim::ScanResult s = sim::simulate_scan(world, caster, sensor, effects, best_t1, a.seed * 2 + 1);
  sim::ScanResult t = sim::simulate_scan(world, caster, sensor, effects, best_t2, a.seed * 2 + 2);
  DemoPair p;
  p.T_gt = t.T_world_sensor.inverse() * s.T_world_sensor;
  p.source = std::move(s.cloud);
  p.target = std::move(t.cloud);
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "simulated %s scene (seed %llu), HDL-64E sweeps at t = %.1f s and %.1f s, %.1f m apart",
                sim::scene_type_name(world.type), static_cast<unsigned long long>(a.seed), best_t1, best_t2, best_d);
  p.what = buf;
  return p;
}

DemoPair user_pair(const DemoArgs& a) {
  DemoPair p;
  if (!a.gt.empty()) p.T_gt = io::read_transform_file(a.gt);
  p.source = io::read_point_cloud(a.source);
  p.target = io::read_point_cloud(a.target);
  p.what = a.source + " -> " + a.target + (p.T_gt ? " (ground truth " + a.gt + ")" : " (no ground truth)");
  return p;
}

DemoPair real_pair(const DemoArgs& a) {
  std::string root = a.kitti_root, pairs_dir = a.pairs_dir;
  if (root.empty()) {
    const std::string shared = find_shared_dir();
    if (shared.empty())
      throw Error(
          "--real: no KITTI data found (../shared/data/kitti00 or $HDMNET_SHARED_DIR); give one with "
          "--kitti-root DIR (DIR/sequences/NN/velodyne, DIR/poses/NN.txt)");
    root = (fs::path(shared) / "data" / "kitti00").string();
    if (pairs_dir.empty()) pairs_dir = (fs::path(root) / "pairs_refined").string();
  }
  const std::vector<ScanPair> pairs = pairs_dir.empty() ? kitti_pairs_from_poses(root, {a.sequence}, 10)
                                                        : kitti_pairs_from_lists(root, pairs_dir, {a.sequence});
  if (pairs.empty()) throw Error("--real: no pairs in sequence " + io::sequence_name(a.sequence) + " of " + root);
  // Default: the pair farthest apart (the benchmark's pairs are ~10 m apart; ICP from the identity fails there).
  int k = a.pair;
  if (k < 0) {
    k = 0;
    for (std::size_t i = 1; i < pairs.size(); ++i)
      if (pairs[i].T_target_source.translation().norm() >
          pairs[static_cast<std::size_t>(k)].T_target_source.translation().norm())
        k = static_cast<int>(i);
  }
  if (k >= static_cast<int>(pairs.size()))
    throw Error("--pair " + std::to_string(k) + ": sequence " + io::sequence_name(a.sequence) + " has " +
                std::to_string(pairs.size()) + " pairs (0-" + std::to_string(pairs.size() - 1) + ")");
  const ScanPair& sp = pairs[static_cast<std::size_t>(k)];
  DemoPair p;
  p.source = io::read_point_cloud(sp.source_path);
  p.target = io::read_point_cloud(sp.target_path);
  p.T_gt = sp.T_target_source;
  p.what = "real KITTI pair " + sp.id + " (" + root + ", " + (pairs_dir.empty() ? "poses" : pairs_dir) + ")";
  return p;
}

struct Row {
  std::string name, label;
  Transform T = Transform::Identity();
  bool valid = false;
  std::string note;
  double time_ms = 0;
};

std::string table_text(const std::vector<Row>& rows, const std::optional<Transform>& T_gt) {
  std::string out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "| %-29s | %8s | %9s | %7s | %9s |\n", "method", "RTE (m)", "RRE (deg)", "success",
                "time (ms)");
  out += buf;
  out += "|-------------------------------|----------|-----------|---------|-----------|\n";
  for (const Row& r : rows) {
    if (r.valid && T_gt) {
      const geometry::PairError e = geometry::evaluate_pair(r.T, *T_gt);
      std::snprintf(buf, sizeof buf, "| %-29s | %8.3f | %9.3f | %7s | %9.0f |", r.label.c_str(), e.rte_m, e.rre_deg,
                    e.success ? "yes" : "no", r.time_ms);
    } else {
      std::snprintf(buf, sizeof buf, "| %-29s | %8s | %9s | %7s | %9.0f |", r.label.c_str(), "-", "-",
                    r.valid ? "-" : "no", r.time_ms);
    }
    out += buf;
    out += "\n";
  }
  for (const Row& r : rows)  // below the table, so that it stays a Markdown table
    if (!r.note.empty()) out += r.label + ": " + r.note + "\n";
  return out;
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void step(const char* fmt, double seconds) {
  std::printf(fmt, seconds);
  std::fflush(stdout);
}

// The options checked, and the methods to run beside HDMNet (which always runs, with its pictures): a typo should not
// cost a minute of simulation.
std::vector<std::string> checked_methods(const DemoArgs& a, const MethodRegistry& registry) {
  if (a.source.empty() != a.target.empty()) throw Error("--source and --target go together");
  if (!a.source.empty() && a.real) throw Error("--real and --source/--target exclude each other");
  if (!a.gt.empty() && a.source.empty()) throw Error("--gt goes with --source/--target (the other pairs bring theirs)");
  if ((!a.kitti_root.empty() || !a.pairs_dir.empty() || a.pair >= 0) && !a.real)
    throw Error("--kitti-root, --pairs-dir and --pair go with --real");
  std::vector<std::string> methods;
  for (const std::string& m : split_commas(a.methods)) {
    if (m == "hdmnet") continue;
    if (m == "hdmnet_icp" && !registry.has(m)) {
      std::printf("note: hdmnet_icp (HDMNet refined by ICP) is not in this build; skipped\n");
      continue;
    }
    if (!registry.has(m)) {
      MethodConfig none;
      (void)registry.create(m, none);  // throws, naming the methods this build has
    }
    methods.push_back(m);
  }
  return methods;
}

// Says loudly that HDMNet's row and pictures mean nothing when it runs with random weights.
void warn_if_untrained(const model::HDMNetRegistration& net, const DemoArgs& a) {
  if (net.trained()) return;
  const std::string why = a.model.empty()
                              ? "no trained model was found (models/hdmnet_kitti.pt) and none was given with --model"
                              : "the checkpoint " + a.model + " is marked as not trained";
  const std::string stars(96, '*');
  std::printf(
      "\n  %s\n  WARNING: HDMNet runs with RANDOM WEIGHTS: %s.\n  Its row, registration.png and "
      "keypoints.png are meaningless.\n  %s\n\n",
      stars.c_str(), why.c_str(), stars.c_str());
  std::fprintf(stderr, "hdmnet: warning: %s\n", net.describe().c_str());
}

// A baseline (or HDMNet + ICP, with the HDMNet row's weights) through the registry, on its own input preparation.
Row baseline_row(const MethodRegistry& registry, const std::string& name, const DemoArgs& a, int threads,
                 const std::string& model_path, bool trained, const DemoPair& pair) {
  std::map<std::string, std::string> settings;
  if (method_uses_model(name)) settings["model"] = model_path;
  MethodConfig config = front_end_config(a.seed, threads, settings);
  const auto t0 = SteadyClock::now();
  std::unique_ptr<RegistrationMethod> method = registry.create(name, config);
  Row row;
  row.name = name;
  row.label = registry.label(name);
  if (name == "hdmnet_icp" && !trained) row.label += " (random weights)";
  try {
    const RegistrationResult r = register_scans(*method, pair.source, pair.target);
    row.T = r.T_target_source;
    row.valid = r.valid;
    if (!r.valid) row.note = r.message;
    row.time_ms = r.timings.end_to_end_ms;  // as the HDMNet row: preprocessing and registration, not the loading
  } catch (const Error& e) {
    row.note = std::string("failed: ") + e.what();
    row.time_ms = ms_since(t0);
  }
  std::printf("  %s: %.0f ms\n", row.label.c_str(), row.time_ms);
  std::fflush(stdout);
  return row;
}

// HDMNet's two pictures (Fig. 5a, 5b), then a bird's-eye view per other method that gave an estimate.
std::vector<std::string> write_pictures(const DemoArgs& a, const DemoPair& pair, const RegistrationDetails& d,
                                        const std::vector<Row>& rows, const std::string& model_path) {
  const PointCloud src_view = display_cloud(pair.source), tgt_view = display_cloud(pair.target);
  const HDMNetFigures figs =
      write_hdmnet_figures(a.out, src_view, tgt_view, d, pair.T_gt, rows.front().label, model::model_id(model_path));
  std::vector<std::string> pictures = {figs.registration, figs.keypoints};
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (!rows[i].valid) continue;
    const std::string path = (fs::path(a.out) / (rows[i].name + ".png")).string();
    std::string title = rows[i].label;
    if (pair.T_gt) title += ": " + error_text(rows[i].T, *pair.T_gt);
    write_alignment_figure(path, src_view, tgt_view, rows[i].T, title);
    pictures.push_back(path);
  }
  return pictures;
}

// The simulated pair itself (source.bin, target.bin, gt.txt), so that it can be fed to `hdmnet visualize`,
// `register` or `eval`; returns the command that shows it again.
std::string save_simulated_pair(const DemoArgs& a, const DemoPair& pair, std::vector<std::string>& files) {
  const std::string s = (fs::path(a.out) / "source.bin").string(), t = (fs::path(a.out) / "target.bin").string(),
                    g = (fs::path(a.out) / "gt.txt").string();
  PointCloud sc = pair.source, tc = pair.target;
  sc.ring.clear();  // KITTI .bin: x y z reflectance
  tc.ring.clear();
  io::write_point_cloud(s, sc);
  io::write_point_cloud(t, tc);
  io::write_transform_file(g, *pair.T_gt, "T_target_source of source.bin -> target.bin, 3x4 row-major [R | t]");
  files.insert(files.end(), {s, t, g});
  return "hdmnet visualize " + s + " " + t + " --gt " + g + " --out DIR";
}

int run_demo(const DemoArgs& a) {
  const auto t_start = SteadyClock::now();
  const MethodRegistry registry = default_method_registry();
  const std::vector<std::string> methods = checked_methods(a, registry);
  make_output_dir(a.out);
  const int threads = a.threads > 0 ? a.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

  std::printf("hdmnet demo\n");
  std::fflush(stdout);
  auto t0 = SteadyClock::now();
  const DemoPair pair = a.real ? real_pair(a) : !a.source.empty() ? user_pair(a) : simulated_pair(a);
  std::printf("  pair: %s\n", pair.what.c_str());
  std::printf("  source %zu points, target %zu points", pair.source.size(), pair.target.size());
  step(" (%.1f s)\n", seconds_since(t0));
  if (pair.T_gt) std::printf("  ground truth: %.2f m apart\n", pair.T_gt->translation().norm());

  // HDMNet, with what it saw and matched.
  configure_libraries(threads);
  const std::string model_path = resolve_model(a.model);
  const auto t_load = SteadyClock::now();
  model::HDMNetRegistrationOptions net_options;
  net_options.model_path = model_path;
  net_options.seed = a.seed;
  model::HDMNetRegistration net(net_options);
  const double load_ms = ms_since(t_load);
  warn_if_untrained(net, a);
  std::printf("  model: %s (%s)\n", net.describe().c_str(), model::model_id(model_path).c_str());
  const RegistrationDetails d = net.register_scans_detailed(pair.source, pair.target);
  std::vector<Row> rows;
  // The checkpoint's architecture named, as eval labels it ("HDMNet (w/o DM)").
  const std::string variant = net.variant();
  const std::string label =
      net.trained() ? (variant.empty() ? "HDMNet" : "HDMNet (" + variant + ")") : "HDMNet (random weights)";
  rows.push_back({"hdmnet", label, d.result.T_target_source, d.result.valid, d.result.valid ? "" : d.result.message,
                  d.result.timings.end_to_end_ms});
  std::printf("  %s: %.0f ms", rows.back().label.c_str(), rows.back().time_ms);
  step(" (model load %.0f ms)\n", load_ms);
  for (const std::string& name : methods)
    rows.push_back(baseline_row(registry, name, a, threads, model_path, net.trained(), pair));

  t0 = SteadyClock::now();
  std::vector<std::string> pictures = write_pictures(a, pair, d, rows, model_path);
  const std::string again = !a.real && a.source.empty() ? save_simulated_pair(a, pair, pictures) : "";
  const std::string table = table_text(rows, pair.T_gt);
  const std::string table_path = (fs::path(a.out) / "table.md").string();
  io::write_file_atomically(table_path, "hdmnet demo: " + pair.what + "\n\n" + table +
                                            "\nsuccess: RTE < 2 m and RRE < 5 deg; time: preprocessing + method\n");
  step("  pictures (%.1f s)\n\n", seconds_since(t0));

  std::printf("%s", table.c_str());
  if (!pair.T_gt) std::printf("(no ground truth: errors cannot be computed)\n");
  std::printf("success: RTE < 2 m and RRE < 5 deg; time: preprocessing + method, on %s\n\n",
              (std::to_string(threads) + (threads == 1 ? " thread" : " threads")).c_str());
  std::printf("HDMNet T_target_source =\n%s\n", matrix_text(d.result.T_target_source).c_str());
  std::printf("output folder: %s\n", fs::weakly_canonical(a.out).string().c_str());
  for (const auto& p : pictures) std::printf("  %s\n", p.c_str());
  std::printf("  %s\n", table_path.c_str());
  if (!again.empty()) std::printf("the same pair again: %s\n", again.c_str());
  if (!net.trained()) std::printf("(HDMNet ran with RANDOM WEIGHTS: see the warning above)\n");
  std::printf("demo finished in %.1f s\n", seconds_since(t_start));
  return 0;
}

}  // namespace

Command add_demo_command(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  CLI::App* sub = app.add_subcommand(
      "demo",
      "Simulate a KITTI-like pair (or take yours, or a real KITTI pair), register it with HDMNet and the "
      "classical baselines, print a Table-1-style table and write pictures");
  sub->add_option("--out", a->out, "Folder for the pictures and table.md (created)")->capture_default_str();
  sub->add_option("--model", a->model, "HDMNet checkpoint (default: the shipped models/hdmnet_kitti.pt)");
  sub->add_option("--methods", a->methods, "Methods beside HDMNet (see hdmnet eval --list-methods)")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "Seed of the simulated world, its sweeps and the sampling")->capture_default_str();
  sub->add_option("--scene", a->scene, "Simulated scene: urban, residential, highway, rural or town")
      ->capture_default_str();
  sub->add_option("--distance", a->distance_m, "Simulated pair: metres between the two sweeps")->capture_default_str();
  sub->add_option("--threads", a->threads, "Threads per method (0 = all cores)")->capture_default_str();
  sub->add_option("--source", a->source, "Your source scan (.bin, .pcd.bin, .pcd, .ply) instead of the simulation");
  sub->add_option("--target", a->target, "Your target scan");
  sub->add_option("--gt", a->gt, "Ground truth for --source/--target: a 4x4 (16 numbers) or 3x4 (12) T_target_source");
  sub->add_flag("--real", a->real, "A real KITTI pair: ../shared/data/kitti00 (pairs_refined), or --kitti-root");
  sub->add_option("--kitti-root", a->kitti_root, "With --real: a KITTI odometry root (sequences/NN/velodyne, poses/)");
  sub->add_option("--pairs-dir", a->pairs_dir,
                  "With --real: HRegNet pair lists DIR/NN.txt (default: pairs from the "
                  "poses, 10 frames apart; ../shared: pairs_refined)");
  sub->add_option("--sequence", a->sequence, "With --real: the sequence")->capture_default_str();
  sub->add_option("--pair", a->pair, "With --real: which pair of the list, 0-based (default: the pair farthest apart)");
  return {sub, [a] { return run_demo(*a); }};
}

}  // namespace hdmnet::cli
