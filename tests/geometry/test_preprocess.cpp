#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/preprocess.h"

using namespace hdmnet;

namespace {
PointCloud random_cloud(std::size_t n, uint64_t seed, double extent = 20.0) {
  Rng rng(seed);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i)
    c.xyz.emplace_back(rng.uniform(-extent, extent), rng.uniform(-extent, extent), rng.uniform(-2, 3));
  c.intensity.resize(n);
  c.ring.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    c.intensity[i] = static_cast<float>(i);
    c.ring[i] = static_cast<uint16_t>(i % 64);
  }
  return c;
}
std::tuple<long, long, long> voxel_of(const Eigen::Vector3f& p, double v) {
  return {static_cast<long>(std::floor(p.x() / v)), static_cast<long>(std::floor(p.y() / v)),
          static_cast<long>(std::floor(p.z() / v))};
}
// Brute-force reference of first-point voxels: walk the input, keep a point when its voxel is new; returns the kept
// points' intensities (which hold the original index).
std::vector<float> first_point_voxel_ids(const PointCloud& c, double v) {
  std::set<std::tuple<long, long, long>> seen;
  std::vector<float> ids;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (seen.insert(voxel_of(c.xyz[i], v)).second) ids.push_back(c.intensity[i]);
  return ids;
}
}  // namespace

TEST(Voxel, FirstPointModeKeepsTheFirstOriginalPointOfEachVoxel) {
  const PointCloud c = random_cloud(20000, 1);
  const double v = 0.3;
  const PointCloud d = voxel_downsample(c, v, geometry::VoxelMode::kFirstPoint);
  const std::vector<float> expected_ids = first_point_voxel_ids(c, v);
  ASSERT_EQ(d.size(), expected_ids.size());
  EXPECT_EQ(d.intensity, expected_ids);  // intensity carries the original index: same points, same order
  for (std::size_t i = 0; i < d.size(); ++i) EXPECT_EQ(d.xyz[i], c.xyz[static_cast<std::size_t>(d.intensity[i])]);
}

TEST(Voxel, CloudsTooWideForPackedKeysGiveTheSameVoxels) {
  // A scan's keys relative to its extent and its indices pack into one 64-bit integer; two points 580 km apart need
  // 21 bits per axis, too many with 15 index bits, and take the other path. Both must equal the brute force.
  PointCloud c = random_cloud(20000, 2);
  c.xyz[100] = {-290000.f, -290000.f, -290000.f};
  c.xyz[7000] = {290000.f, 290000.f, 290000.f};
  const double v = 0.3;
  EXPECT_EQ(voxel_downsample(c, v, geometry::VoxelMode::kFirstPoint).intensity, first_point_voxel_ids(c, v));
  // A single point (0 index bits) and an empty cloud (no extent: the pairs' path).
  PointCloud one;
  one.xyz = {{1.f, 2.f, 3.f}};
  EXPECT_EQ(voxel_downsample(one, v).xyz, one.xyz);
  EXPECT_EQ(voxel_downsample(PointCloud{}, v).size(), 0u);
}

TEST(Voxel, CentroidModeAveragesEachVoxel) {
  PointCloud c;
  c.xyz = {{0.05f, 0.05f, 0.05f}, {0.25f, 0.15f, 0.05f}, {1.0f, 1.0f, 1.0f}, {0.15f, 0.25f, 0.2f}};
  c.intensity = {1, 2, 10, 3};
  const PointCloud d = voxel_downsample(c, 0.3, geometry::VoxelMode::kCentroid);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_TRUE(d.xyz[0].isApprox(Eigen::Vector3f(0.15f, 0.15f, 0.1f), 1e-6f));
  EXPECT_FLOAT_EQ(d.intensity[0], 2.f);
  EXPECT_EQ(d.xyz[1], Eigen::Vector3f(1, 1, 1));
}

TEST(Voxel, NegativeCoordinatesFloorCorrectly) {
  PointCloud c;
  c.xyz = {{-0.01f, 0, 0}, {0.01f, 0, 0}, {-0.29f, 0, 0}};
  EXPECT_EQ(voxel_downsample(c, 0.3).size(), 2u);  // -0.01 and -0.29 share voxel -1; 0.01 is in voxel 0
}

TEST(Voxel, RejectsBadInput) {
  PointCloud c = random_cloud(10, 2);
  EXPECT_THROW(voxel_downsample(c, 0.0), Error);
  EXPECT_THROW(voxel_downsample(c, -1.0), Error);
  c.xyz[3].x() = std::nanf("");
  EXPECT_THROW(voxel_downsample(c, 0.3), Error);
}

TEST(RandomSample, WithoutReplacementWhenLongEnough) {
  const auto idx = geometry::random_sample_indices(1000, 300, 5);
  ASSERT_EQ(idx.size(), 300u);
  EXPECT_EQ(std::set<std::size_t>(idx.begin(), idx.end()).size(), 300u);
  for (auto i : idx) EXPECT_LT(i, 1000u);
  EXPECT_EQ(idx, geometry::random_sample_indices(1000, 300, 5));  // seeded
  EXPECT_NE(idx, geometry::random_sample_indices(1000, 300, 6));
}

TEST(RandomSample, ExactSizeIsAPermutation) {
  const auto idx = geometry::random_sample_indices(500, 500, 9);
  EXPECT_EQ(std::set<std::size_t>(idx.begin(), idx.end()).size(), 500u);
}

TEST(RandomSample, PadsShortCloudsByDuplicatesKeepingEveryPoint) {
  const auto idx = geometry::random_sample_indices(100, 256, 3);
  ASSERT_EQ(idx.size(), 256u);
  std::map<std::size_t, int> count;
  for (auto i : idx) ++count[i];
  EXPECT_EQ(count.size(), 100u);  // every original point at least once
  int total = 0;
  for (auto& [i, n] : count) {
    EXPECT_LT(i, 100u);
    total += n;
  }
  EXPECT_EQ(total, 256);
}

TEST(RandomSample, RoughlyUniform) {
  // Each of 10 points drawn into 5-of-10 samples should appear in about half of 4000 draws.
  std::vector<int> hits(10, 0);
  for (uint64_t s = 0; s < 4000; ++s)
    for (auto i : geometry::random_sample_indices(10, 5, s)) ++hits[i];
  for (int h : hits) EXPECT_NEAR(h, 2000, 200);
}

TEST(RandomSample, Errors) {
  EXPECT_THROW(geometry::random_sample_indices(0, 10, 0), Error);
  EXPECT_THROW(geometry::random_sample_indices(10, 0, 0), Error);
}

TEST(Preprocess, VoxelThenSampleIsDeterministic) {
  const PointCloud c = random_cloud(50000, 4);
  geometry::PreprocessOptions o;
  o.num_points = 4096;
  o.seed = 11;
  const PointCloud a = preprocess(c, o), b = preprocess(c, o);
  ASSERT_EQ(a.size(), 4096u);
  EXPECT_EQ(a.xyz, b.xyz);
  // Every sampled point is a voxel representative: no two share a voxel.
  std::set<std::tuple<long, long, long>> voxels;
  for (const auto& p : a.xyz) voxels.insert(voxel_of(p, 0.3));
  EXPECT_EQ(voxels.size(), 4096u);
}

TEST(Rng, UniformIndexBoundsAndNormalMoments) {
  Rng rng(1);
  for (int i = 0; i < 10000; ++i) EXPECT_LT(rng.uniform_index(7), 7u);
  double sum = 0, sq = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    sum += x;
    sq += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sq / n, 1.0, 0.01);
}

TEST(Preprocess, PreparePairSamplesTheTargetWithTheNextSeed) {
  const PointCloud a = random_cloud(30000, 11), b = random_cloud(30000, 12);
  geometry::PreprocessOptions o;
  o.voxel_size_m = 0.5;
  o.num_points = 4096;
  o.seed = 41;
  const geometry::PreparedPair p = prepare_pair(a, b, o);
  // By hand: the source with seed 41, the target with 42.
  EXPECT_EQ(p.source.xyz, preprocess(a, o).xyz);
  geometry::PreprocessOptions t = o;
  t.seed = 42;
  EXPECT_EQ(p.target.xyz, preprocess(b, t).xyz);
  // The same cloud on both sides is not sampled the same way twice.
  const geometry::PreparedPair same = prepare_pair(a, a, o);
  EXPECT_NE(same.source.xyz, same.target.xyz);
}

TEST(Preprocess, DegenerateCloudsAreNotRegistrable) {
  // By hand: 99 well-spread points are too few, 100 are enough; a 100 m line has no spread across it.
  PointCloud few = random_cloud(99, 21), enough = random_cloud(100, 21);
  EXPECT_NE(registrable_problem(few).find("99 points after voxelisation, fewer than the 100"), std::string::npos);
  EXPECT_EQ(registrable_problem(enough), "");
  PointCloud line;
  for (int i = 0; i < 1000; ++i) line.xyz.emplace_back(0.1f * static_cast<float>(i), 0.f, 0.01f * (i % 3));
  EXPECT_NE(registrable_problem(line).find("lie on a line"), std::string::npos) << registrable_problem(line);
  geometry::PreprocessOptions o;
  o.num_points = 512;
  EXPECT_THROW(prepare_pair(random_cloud(20000, 22), line, o), Error);
  try {
    prepare_pair(line, random_cloud(20000, 22), o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("source cannot be registered", 0), 0u) << e.what();
  }
}

// FNV-1a against the published 64-bit test vectors (from FNV's reference page), with the standard offset basis;
// chaining two calls equals one call over the concatenated bytes.
TEST(Random, Fnv1aMatchesTheReferenceVectors) {
  constexpr uint64_t kStandardOffset = 14695981039346656037ull;
  EXPECT_EQ(hdmnet::fnv1a("", 0, kStandardOffset), 0xcbf29ce484222325ull);
  EXPECT_EQ(hdmnet::fnv1a("a", 1, kStandardOffset), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(hdmnet::fnv1a("foobar", 6, kStandardOffset), 0x85944171f73967e8ull);
  EXPECT_EQ(hdmnet::fnv1a("bar", 3, hdmnet::fnv1a("foo", 3)), hdmnet::fnv1a("foobar", 6));
}
