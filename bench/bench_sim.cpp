// Google Benchmark of the simulator on one core: a full HDL-64E sweep (ray casting plus effects) per scene type,
// the bare Embree ray casting of that sweep's rays, the HDL-32E sweep, and world generation with its BVH build.
// The simulator's budget: a 120k-point scan in under 0.5 s on one core.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "hdmnet/sim/scan.h"

using namespace hdmnet;
using namespace hdmnet::sim;

namespace {

struct Fixture {
  World world;
  std::unique_ptr<RayCaster> caster;
};

const Fixture& fixture(SceneType type) {
  static std::map<SceneType, std::unique_ptr<Fixture>> cache;
  auto& f = cache[type];
  if (!f) {
    f = std::make_unique<Fixture>();
    WorldOptions o;
    o.type = type;
    o.duration_s = 30.0;
    f->world = generate_world(o, 7);
    f->caster = std::make_unique<RayCaster>(f->world.static_mesh);
  }
  return *f;
}

void BM_Hdl64eSweep(benchmark::State& state) {
  const auto type = static_cast<SceneType>(state.range(0));
  const Fixture& f = fixture(type);
  const SensorModel sensor = hdl64e_kitti();
  const ScanEffects fx;
  double points = 0, frames = 0;
  uint64_t seed = 0;
  for (auto _ : state) {
    const double t = 1.0 + static_cast<double>(seed % 250) * 0.1;
    const ScanResult r = simulate_scan(f.world, *f.caster, sensor, fx, t, seed++);
    points += static_cast<double>(r.cloud.size());
    frames += 1;
    benchmark::DoNotOptimize(r.cloud.xyz.data());
  }
  state.SetLabel(scene_type_name(type));
  state.counters["points_per_scan"] = points / frames;
  state.counters["triangles"] = static_cast<double>(f.world.static_mesh.num_triangles());
  state.counters["scans_per_s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Hdl64eSweep)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

void BM_Hdl32eSweep(benchmark::State& state) {
  const Fixture& f = fixture(SceneType::kUrban);
  const SensorModel sensor = hdl32e_nuscenes();
  const ScanEffects fx;
  double points = 0, frames = 0;
  uint64_t seed = 0;
  for (auto _ : state) {
    const ScanResult r =
        simulate_scan(f.world, *f.caster, sensor, fx, 1.0 + static_cast<double>(seed % 250) * 0.1, seed);
    ++seed;
    points += static_cast<double>(r.cloud.size());
    frames += 1;
  }
  state.counters["points_per_scan"] = points / frames;
}
BENCHMARK(BM_Hdl32eSweep)->Unit(benchmark::kMillisecond);

// Only the Embree part: the 133k rays of one HDL-64E sweep from a fixed pose.
void BM_EmbreeRaysOfOneSweep(benchmark::State& state) {
  const Fixture& f = fixture(SceneType::kUrban);
  const SensorModel s = hdl64e_kitti();
  const Transform T = sensor_pose(f.world, s, 5.0);
  std::vector<Ray> rays;
  for (int c = 0; c < s.azimuth_columns; ++c)
    for (int b = 0; b < s.num_beams(); ++b) {
      const double az = -M_PI + 2.0 * M_PI * c / s.azimuth_columns, el = s.elevations_deg[b] * M_PI / 180.0;
      Ray r;
      r.origin = (T * Eigen::Vector3d(0, 0, s.beam_height_offsets_m[b])).cast<float>();
      r.direction =
          (T.linear() * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)))
              .cast<float>();
      r.tfar_m = 120.0f;
      rays.push_back(r);
    }
  std::vector<Hit> hits;
  for (auto _ : state) {
    f.caster->intersect(rays, hits);
    benchmark::DoNotOptimize(hits.data());
  }
  state.counters["rays"] = static_cast<double>(rays.size());
  state.counters["Mrays_per_s"] = benchmark::Counter(
      static_cast<double>(rays.size()) * static_cast<double>(state.iterations()) / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EmbreeRaysOfOneSweep)->Unit(benchmark::kMillisecond);

// A world for a 20 s drive (200 KITTI frames) and its static BVH.
void BM_GenerateWorldAndBvh(benchmark::State& state) {
  const auto type = static_cast<SceneType>(state.range(0));
  uint64_t seed = 1;
  double tris = 0, n = 0;
  for (auto _ : state) {
    WorldOptions o;
    o.type = type;
    o.duration_s = 20.0;
    const World w = generate_world(o, seed++);
    const RayCaster rc(w.static_mesh);
    tris += static_cast<double>(w.static_mesh.num_triangles());
    n += 1;
  }
  state.SetLabel(scene_type_name(type));
  state.counters["triangles"] = tris / n;
}
BENCHMARK(BM_GenerateWorldAndBvh)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
