#include "hdmnet/geometry/preprocess.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <future>
#include <numeric>
#include <system_error>
#include <thread>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"

namespace hdmnet::geometry {

VoxelMode parse_voxel_mode(const std::string& name) {
  if (name == "first") return VoxelMode::kFirstPoint;
  if (name == "centroid") return VoxelMode::kCentroid;
  throw Error("unknown voxel mode '" + name + "' (expected first or centroid)");
}

PointCloud voxel_downsample(const PointCloud& cloud, double voxel_size_m, VoxelMode mode) {
  if (!(voxel_size_m > 0.0)) throw Error("voxel size must be positive, got " + std::to_string(voxel_size_m));
  cloud.check_consistent("voxel_downsample");
  const std::size_t n = cloud.size();
  // Integer voxel coordinates, checked, and their range per axis.
  const double inv = 1.0 / voxel_size_m;
  constexpr int64_t kLimit = int64_t{1} << 20;  // +-1M voxels per axis (21 bits), 300 km at 0.3 m
  std::vector<std::array<int32_t, 3>> coords(n);
  std::array<int64_t, 3> lo{kLimit, kLimit, kLimit}, hi{-kLimit, -kLimit, -kLimit};
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = cloud.xyz[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw Error("voxel_downsample: point " + std::to_string(i) + " has a non-finite coordinate");
    for (int a = 0; a < 3; ++a) {
      const int64_t c = static_cast<int64_t>(std::floor(p[a] * inv));
      if (c < -kLimit || c >= kLimit)
        throw Error("voxel_downsample: point " + std::to_string(i) + " lies beyond the voxel grid's range");
      coords[i][a] = static_cast<int32_t>(c);
      lo[a] = std::min(lo[a], c);
      hi[a] = std::max(hi[a], c);
    }
  }
  // Sort (voxel key, index) pairs: a stable order that groups each voxel's points with the first one leading. When
  // the keys relative to the cloud's own extent and the index fit in 64 bits together (a LiDAR scan at 0.3 m: about
  // 30 + 17 bits), one packed integer per point is sorted, about twice as fast as the pairs; otherwise the pairs with
  // 21 bits per axis.
  auto bits = [](uint64_t v) { return v == 0 ? 0 : 64 - __builtin_clzll(v); };
  std::array<int, 3> axis_bits{};
  for (int a = 0; a < 3; ++a) axis_bits[a] = bits(static_cast<uint64_t>(hi[a] - lo[a]));
  const int index_bits = bits(n == 0 ? 0 : n - 1);
  std::vector<std::pair<uint64_t, uint32_t>> keyed(n);
  if (axis_bits[0] + axis_bits[1] + axis_bits[2] + index_bits <= 64) {
    std::vector<uint64_t> packed(n);
    for (std::size_t i = 0; i < n; ++i) {
      uint64_t key = 0;
      for (int a = 0; a < 3; ++a) key = (key << axis_bits[a]) | static_cast<uint64_t>(coords[i][a] - lo[a]);
      packed[i] = (key << index_bits) | i;
    }
    std::sort(packed.begin(), packed.end());
    const uint64_t index_mask = (uint64_t{1} << index_bits) - 1;
    for (std::size_t i = 0; i < n; ++i)
      keyed[i] = {packed[i] >> index_bits, static_cast<uint32_t>(packed[i] & index_mask)};
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      uint64_t key = 0;
      for (int a = 0; a < 3; ++a) key = (key << 21) | static_cast<uint64_t>(coords[i][a] + kLimit);
      keyed[i] = {key, static_cast<uint32_t>(i)};
    }
    std::sort(keyed.begin(), keyed.end());
  }

  // One group per voxel; emitted in the order of each group's first (smallest) index.
  struct Group {
    uint32_t first;
    uint32_t begin, end;
  };
  std::vector<Group> groups;
  for (std::size_t b = 0; b < n;) {
    std::size_t e = b + 1;
    while (e < n && keyed[e].first == keyed[b].first) ++e;
    groups.push_back({keyed[b].second, static_cast<uint32_t>(b), static_cast<uint32_t>(e)});
    b = e;
  }
  std::sort(groups.begin(), groups.end(), [](const Group& a, const Group& b) { return a.first < b.first; });

  PointCloud out;
  out.reserve(groups.size(), cloud.has_intensity(), cloud.has_ring());
  for (const auto& g : groups) {
    out.push_back_from(cloud, g.first);
    if (mode == VoxelMode::kCentroid) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double isum = 0.0;
      for (uint32_t k = g.begin; k < g.end; ++k) {
        sum += cloud.xyz[keyed[k].second].cast<double>();
        if (cloud.has_intensity()) isum += cloud.intensity[keyed[k].second];
      }
      const double count = g.end - g.begin;
      out.xyz.back() = (sum / count).cast<float>();
      if (cloud.has_intensity()) out.intensity.back() = static_cast<float>(isum / count);
    }
  }
  return out;
}

std::vector<std::size_t> random_sample_indices(std::size_t size, std::size_t n, uint64_t seed) {
  if (size == 0) throw Error("random_sample: the cloud is empty");
  if (n == 0) throw Error("random_sample: the number of points must be positive");
  Rng rng(seed);
  std::vector<std::size_t> idx(size);
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  if (size >= n) {
    // Partial Fisher-Yates: the first n entries become a uniform random subset in random order.
    for (std::size_t i = 0; i < n; ++i) std::swap(idx[i], idx[i + rng.uniform_index(size - i)]);
    idx.resize(n);
    return idx;
  }
  // Short cloud: every point once, then duplicates of uniformly drawn points, then one shuffle so that duplicates
  // are not all at the end (the network's FPS starts at index 0).
  idx.reserve(n);
  while (idx.size() < n) idx.push_back(rng.uniform_index(size));
  for (std::size_t i = n - 1; i > 0; --i) std::swap(idx[i], idx[rng.uniform_index(i + 1)]);
  return idx;
}

PointCloud random_sample(const PointCloud& cloud, std::size_t n, uint64_t seed) {
  return cloud.select(random_sample_indices(cloud.size(), n, seed));
}

PointCloud preprocess(const PointCloud& cloud, const PreprocessOptions& options) {
  PointCloud out = options.voxel_size_m > 0 ? voxel_downsample(cloud, options.voxel_size_m, options.voxel_mode) : cloud;
  if (out.empty()) throw Error("preprocess: the cloud is empty after voxelisation");
  if (options.num_points > 0) out = random_sample(out, options.num_points, options.seed);
  return out;
}

std::string registrable_problem(const PointCloud& voxelised) {
  const std::size_t n = voxelised.size();
  if (n < kMinRegistrationPoints)
    return std::to_string(n) + " point" + (n == 1 ? "" : "s") + " after voxelisation, fewer than the " +
           std::to_string(kMinRegistrationPoints) + " a registration needs";
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : voxelised.xyz) mean += p.cast<double>();
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : voxelised.xyz) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(n);
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues();
  const double spread = std::sqrt(std::max(0.0, ev(1)));  // ascending: ev(1) is the second largest
  if (!(spread >= kMinRegistrationSpreadM)) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the points lie on a line (spread %.3f m across it, under %.1f m)", spread,
                  kMinRegistrationSpreadM);
    return buf;
  }
  return {};
}

PreparedPair prepare_pair(const PointCloud& source, const PointCloud& target, const PreprocessOptions& options) {
  auto one = [&options](const PointCloud& cloud, uint64_t seed, const char* what) {
    PointCloud v = options.voxel_size_m > 0 ? voxel_downsample(cloud, options.voxel_size_m, options.voxel_mode) : cloud;
    const std::string problem = registrable_problem(v);
    if (!problem.empty()) throw Error(std::string(what) + " cannot be registered: " + problem);
    return options.num_points > 0 ? random_sample(v, options.num_points, seed) : v;
  };
  // The target's seed is the source's + 1, so that the two samples are independent. With voxels to compute and more
  // than one core, the two clouds are prepared on two threads (each step is a pure function of its cloud): half the
  // wait on a 2-core machine. (A std::async future waits for its thread when destroyed, so a throwing source still
  // waits for the target's.)
  std::future<PointCloud> t;
  if (options.voxel_size_m > 0 && std::thread::hardware_concurrency() > 1) {
    try {
      t = std::async(std::launch::async, one, std::cref(target), options.seed + 1, "target");
    } catch (const std::system_error&) {
      // no thread to be had: prepare the target after the source
    }
  }
  PointCloud s = one(source, options.seed, "source");
  return {std::move(s), t.valid() ? t.get() : one(target, options.seed + 1, "target")};
}

}  // namespace hdmnet::geometry
