#include "hdmnet/sim/scan.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>

#include "hdmnet/core/error.h"

namespace hdmnet::sim {

Transform sensor_pose(const World& world, const SensorModel& sensor, double t) {
  return world.ego_pose(t) * sensor.T_ego_sensor;
}

namespace {

// Entry distance of the ray o + t d into the box, or infinity when it misses (or starts inside).
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const EgoBox& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < b.min_m[k] || o[k] > b.max_m[k]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double a = (b.min_m[k] - o[k]) / d[k], c = (b.max_m[k] - o[k]) / d[k];
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a);
    t1 = std::min(t1, c);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0 > 0.0 ? t0 : std::numeric_limits<double>::infinity();
}

// One ray's report; range <= 0 where there is none.
struct Return {
  float range = -1.0f, intensity = 0.0f;
  Material material = Material::kAsphalt;
  bool dynamic = false;
};

// Moving agents near the sensor, at the start and the end of the sweep (linear motion in between); null without.
std::unique_ptr<DynamicScene> moving_agents(const World& world, const RayCaster& caster, const SensorModel& sensor,
                                            const ScanEffects& fx, double t_ref, const Transform& T_world_sensor) {
  const double T = sensor.sweep_duration_s();
  if (!fx.moving_agents || world.agents.empty()) return nullptr;
  const double t0 = fx.motion_distortion ? t_ref - T / 2 : t_ref, t1 = fx.motion_distortion ? t_ref + T / 2 : t_ref;
  const double s_ego0 = world.drive.s_at(t0), s_ego1 = world.drive.s_at(t1);
  TriangleMesh m0, m1;
  const Eigen::Vector3d centre = T_world_sensor.translation();
  for (const auto& a : world.agents) {
    const double s = agent_arc_length(a, t_ref, world.drive.s_at(t_ref));
    if (s < 0.0 || s > world.route.length_m()) continue;
    const Transform P0 = agent_pose(a, world.route, t0, s_ego0);
    if ((P0.translation() - centre).norm() > sensor.max_range_m + 10.0) continue;
    TriangleMesh a0 = a.mesh, a1 = a.mesh;
    a0.transform(P0);
    a1.transform(agent_pose(a, world.route, t1, s_ego1));
    m0.append(a0);
    m1.append(a1);
  }
  return m0.triangles.empty() ? nullptr : caster.build_dynamic(m0, m1);
}

// What the sensor reports of each ray's hit (slot b * C + c; range <= 0 where nothing): the detection, dropout,
// glass, range and intensity noise, in ray order (a fixed number of random draws per ray keeps the stream
// reproducible). Counts the rays that see nothing or are dropped in `out`.
std::vector<Return> apply_effects(const std::vector<Ray>& rays, const std::vector<Hit>& hits,
                                  const std::vector<uint32_t>& ray_slot, std::size_t n, const SensorModel& sensor,
                                  const ScanEffects& fx, Rng& rng, ScanResult& out) {
  std::vector<Return> returns(n);
  const double log_p50 = std::log(0.1 / (fx.detection_range_m * fx.detection_range_m));
  for (std::size_t k = 0; k < rays.size(); ++k) {
    const double u_detect = rng.uniform01(), u_drop = rng.uniform01(), u_pass = rng.uniform01(),
                 u_depth = rng.uniform01();
    const double noise = rng.normal(), inoise = rng.normal();
    const Hit& h = hits[k];
    if (!h.valid()) {
      ++out.no_hit;  // sky, or nothing within the maximum range
      continue;
    }
    const MaterialOptics optics = material_optics(h.material);
    double r = h.distance_m;
    double cos_i = std::abs(static_cast<double>(h.normal.dot(rays[k].direction)));
    double rho = std::clamp(optics.reflectivity * h.albedo_scale, 0.01, 1.0);
    const bool interior =
        u_pass >= optics.pass_probability && u_pass < optics.pass_probability + optics.interior_probability;
    if (interior) {
      // Through the glazing onto something indoors: a diffuse surface some way behind the pane.
      r += optics.interior_depth_m * (0.1 + 0.9 * u_depth);
      rho = 0.3;
      cos_i = 0.7;
    }
    if (optics.retro_reflective) cos_i = std::max(cos_i, 0.8);
    bool keep = r >= sensor.min_range_m && cos_i >= fx.min_cos_incidence && u_drop >= fx.random_dropout &&
                u_pass >= optics.pass_probability;
    if (keep) {
      const double log_p = std::log(rho * std::pow(cos_i, fx.incidence_exponent) / (r * r));
      const double p_detect = 1.0 / (1.0 + std::exp(-(log_p - log_p50) / fx.detection_softness));
      keep = u_detect < p_detect;
    }
    if (!keep) {
      ++out.dropped;
      continue;
    }
    Return& ret = returns[ray_slot[k]];
    const std::size_t beam = ray_slot[k] / static_cast<uint32_t>(sensor.azimuth_columns);
    const double bias = fx.beam_range_error_m.empty() ? 0.0 : fx.beam_range_error_m[beam];
    ret.range = static_cast<float>(r + bias + fx.range_noise_m * noise);
    // Reported intensity: compressed in reflectivity and mildly weakened at oblique incidence (KITTI's dark
    // asphalt still reads ~0.2-0.25); retro-reflectors near saturation.
    const double base =
        optics.retro_reflective ? 0.7 + 0.25 * rho : 0.1 + 0.6 * std::pow(rho, 0.6) * (0.6 + 0.4 * cos_i);
    ret.intensity = static_cast<float>(std::clamp(base + fx.intensity_noise * inoise, 0.0, 0.99));
    ret.material = h.material;
    ret.dynamic = h.dynamic;
  }
  return returns;
}

// The returns as the sweep's cloud and labels, ring by ring from the highest beam, each ring counter-clockwise
// from azimuth 0 (KITTI's order). `azimuth(c)`: column c's azimuth. `to_reference`, when not empty: per column, the
// transform from the sensor frame it fired in to the sweep's reference frame (a deskewed sweep).
void write_cloud(const std::vector<Return>& returns, const std::vector<Eigen::Vector3f>& dir_local,
                 const SensorModel& sensor, const std::function<double(int)>& azimuth,
                 const std::vector<Eigen::Isometry3f>& to_reference, ScanResult& out) {
  const int B = sensor.num_beams(), C = sensor.azimuth_columns;
  const std::size_t n = static_cast<std::size_t>(B) * C;
  std::vector<int> columns(C);
  std::iota(columns.begin(), columns.end(), 0);
  auto az_ccw = [&](int c) {
    double a = std::fmod(azimuth(c), 2.0 * M_PI);
    return a < 0 ? a + 2.0 * M_PI : a;
  };
  std::sort(columns.begin(), columns.end(), [&](int a, int b) { return az_ccw(a) < az_ccw(b); });
  out.cloud.reserve(n / 2, true, true);
  for (int b = 0; b < B; ++b) {
    const Eigen::Vector3f o(0.0f, 0.0f, static_cast<float>(sensor.beam_height_offsets_m[b]));
    for (int c : columns) {
      const std::size_t slot = static_cast<std::size_t>(b) * C + c;
      const Return& ret = returns[slot];
      if (ret.range <= 0.0f) continue;
      const Eigen::Vector3f p = o + ret.range * dir_local[slot];
      out.cloud.xyz.push_back(to_reference.empty() ? p : to_reference[c] * p);
      out.cloud.intensity.push_back(ret.intensity);
      out.cloud.ring.push_back(static_cast<uint16_t>(b));
      out.labels.material.push_back(ret.material);
      out.labels.dynamic.push_back(ret.dynamic ? 1 : 0);
    }
  }
}

}  // namespace

void draw_calibration_error(ScanEffects& fx, int num_beams, const CalibrationErrorSigmas& sigmas, uint64_t seed) {
  if (!(sigmas.elevation_deg >= 0.0 && sigmas.azimuth_deg >= 0.0 && sigmas.range_m >= 0.0 && num_beams > 0))
    throw Error("draw_calibration_error: the deviations must be >= 0 and the sensor have beams");
  Rng rng(seed);
  auto draw = [&](std::vector<double>& v, double sigma) {
    v.clear();
    if (sigma > 0.0)
      for (int b = 0; b < num_beams; ++b) v.push_back(sigma * rng.normal());
  };
  draw(fx.beam_elevation_error_deg, sigmas.elevation_deg);
  draw(fx.beam_azimuth_error_deg, sigmas.azimuth_deg);
  draw(fx.beam_range_error_m, sigmas.range_m);
}

namespace {

void check_effects(const SensorModel& sensor, const ScanEffects& fx) {
  if (!(fx.range_noise_m >= 0.0 && fx.random_dropout >= 0.0 && fx.random_dropout <= 1.0 && fx.detection_range_m > 0.0 &&
        fx.detection_softness > 0.0))
    throw Error("simulate_scan: invalid effect parameters");
  for (const auto* v : {&fx.beam_elevation_error_deg, &fx.beam_azimuth_error_deg, &fx.beam_range_error_m})
    if (!v->empty() && static_cast<int>(v->size()) != sensor.num_beams())
      throw Error("simulate_scan: the calibration error has " + std::to_string(v->size()) + " beams, the sensor " +
                  std::to_string(sensor.num_beams()));
}

// The sweep's columns: each one's firing time as a fraction tau of the sweep, and its azimuth. The scanner turns
// counter-clockwise seen from above (azimuth increasing), starting behind the car, so it faces forward (azimuth 0)
// at the middle of the sweep, t_ref (KITTI's cameras are triggered then). The direction is the real scans': static
// structure behind the car is nearer on the right of the seam than on its left, by speed x sweep time
// (docs/design/realism.md). A clockwise sensor (SensorModel::counter_clockwise false) turns the other way from the
// same start.
struct SweepColumns {
  std::vector<double> tau;
  bool counter_clockwise = true;
  double azimuth(int c) const { return counter_clockwise ? -M_PI + 2.0 * M_PI * tau[c] : M_PI - 2.0 * M_PI * tau[c]; }
};

// Every ray of the sweep that leaves the ego vehicle, column by column (one stream per column is coherent for
// Embree), from each column's pose; with the direction each slot b * C + c reports its point along.
struct SweepRays {
  std::vector<Ray> rays;
  std::vector<uint32_t> slot;              // b * C + c of each cast ray
  std::vector<Eigen::Vector3f> dir_local;  // per slot
};

SweepRays sweep_rays(const SensorModel& sensor, const ScanEffects& fx, const SweepColumns& columns,
                     const std::vector<Transform>& pose, Rng& rng, ScanResult& out) {
  const int B = sensor.num_beams(), C = sensor.azimuth_columns;
  // The rays leave at the true angles (the table's plus the unit's error); the points are computed at the table's,
  // as the sensor believes them.
  std::vector<double> sin_el(B), cos_el(B), sin_fired(B), cos_fired(B);
  for (int b = 0; b < B; ++b) {
    const double el = sensor.elevations_deg[b] * M_PI / 180.0;
    const double err = fx.beam_elevation_error_deg.empty() ? 0.0 : fx.beam_elevation_error_deg[b] * M_PI / 180.0;
    sin_el[b] = std::sin(el);
    cos_el[b] = std::cos(el);
    sin_fired[b] = std::sin(el + err);
    cos_fired[b] = std::cos(el + err);
  }
  const Eigen::Matrix3d R_es = sensor.T_ego_sensor.linear();
  const Eigen::Vector3d t_es = sensor.T_ego_sensor.translation();
  const std::size_t n = static_cast<std::size_t>(B) * C;
  SweepRays sr;
  sr.rays.reserve(n);
  sr.slot.reserve(n);
  sr.dir_local.resize(n);
  const double jitter = fx.azimuth_jitter_deg * M_PI / 180.0;
  for (int c = 0; c < C; ++c) {
    const double az0 = columns.azimuth(c);
    const Eigen::Matrix3d R = pose[c].linear();
    const Eigen::Vector3d t = pose[c].translation();
    for (int b = 0; b < B; ++b) {
      const double az = az0 + jitter * rng.normal();
      const double az_fired = fx.beam_azimuth_error_deg.empty() ? az : az + fx.beam_azimuth_error_deg[b] * M_PI / 180.0;
      const Eigen::Vector3d d(cos_fired[b] * std::cos(az_fired), cos_fired[b] * std::sin(az_fired), sin_fired[b]);
      const Eigen::Vector3d o(0.0, 0.0, sensor.beam_height_offsets_m[b]);
      const std::size_t slot = static_cast<std::size_t>(b) * C + c;
      sr.dir_local[slot] = Eigen::Vector3d(cos_el[b] * std::cos(az), cos_el[b] * std::sin(az), sin_el[b]).cast<float>();
      ++out.rays;
      if (fx.self_occlusion) {
        const Eigen::Vector3d oe = R_es * o + t_es, de = R_es * d;
        bool blocked = false;
        for (const auto& box : sensor.ego_body) blocked = blocked || ray_box(oe, de, box) < sensor.max_range_m;
        if (blocked) {
          ++out.blocked_by_ego;
          continue;
        }
      }
      Ray r;
      r.origin = (R * o + t).cast<float>();
      r.direction = (R * d).normalized().cast<float>();
      r.tfar_m = static_cast<float>(sensor.max_range_m);
      r.time = static_cast<float>(fx.motion_distortion ? columns.tau[c] : 0.5);
      sr.rays.push_back(r);
      sr.slot.push_back(static_cast<uint32_t>(slot));
    }
  }
  return sr;
}

}  // namespace

ScanResult simulate_scan(const World& world, const RayCaster& caster, const SensorModel& sensor, const ScanEffects& fx,
                         double t_ref, uint64_t seed) {
  sensor.validate();
  check_effects(sensor, fx);
  Rng rng(seed);
  const int C = sensor.azimuth_columns;
  const double T = sensor.sweep_duration_s();
  const double phase = rng.uniform01();  // firing azimuths are not aligned from sweep to sweep
  SweepColumns columns;
  columns.counter_clockwise = sensor.counter_clockwise;
  columns.tau.resize(C);
  std::vector<Transform> pose(C);
  for (int c = 0; c < C; ++c) {
    columns.tau[c] = (c + phase) / C;
    const double t = fx.motion_distortion ? t_ref + (columns.tau[c] - 0.5) * T : t_ref;
    pose[c] = sensor_pose(world, sensor, t);
  }
  ScanResult out;
  out.T_world_sensor = sensor_pose(world, sensor, t_ref);

  const std::unique_ptr<DynamicScene> dynamic = moving_agents(world, caster, sensor, fx, t_ref, out.T_world_sensor);
  const SweepRays sr = sweep_rays(sensor, fx, columns, pose, rng, out);
  std::vector<Hit> hits;
  caster.intersect(sr.rays, hits, dynamic.get());
  const std::size_t n = static_cast<std::size_t>(sensor.num_beams()) * C;
  const std::vector<Return> returns = apply_effects(sr.rays, hits, sr.slot, n, sensor, fx, rng, out);
  // Each column fires from the pose at its own time and reports its points in that frame, unless the sensor's sweeps
  // come deskewed: then they are moved into the frame at t_ref, as nuScenes moves its sweeps' (to their end: the
  // same up to the reference time, which the ground truth follows). The world is then rigid, but where the beams met
  // it is still a moving sensor's: the rings on the road do not close where the sweep starts and ends.
  std::vector<Eigen::Isometry3f> to_reference;
  if (fx.motion_distortion && sensor.deskewed)
    for (int c = 0; c < C; ++c) to_reference.push_back((out.T_world_sensor.inverse() * pose[c]).cast<float>());
  write_cloud(
      returns, sr.dir_local, sensor, [&](int c) { return columns.azimuth(c); }, to_reference, out);
  return out;
}

}  // namespace hdmnet::sim
