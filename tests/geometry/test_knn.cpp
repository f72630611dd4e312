#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "hdmnet/core/error.h"
#include "hdmnet/core/random.h"
#include "hdmnet/geometry/knn.h"

using namespace hdmnet;

namespace {
std::vector<Eigen::Vector3f> random_points(std::size_t n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3f> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-3, 3));
  return p;
}
// Brute force: squared distances of every point, sorted ascending (ties by index).
std::vector<std::pair<float, uint32_t>> brute(const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& q) {
  std::vector<std::pair<float, uint32_t>> d;
  for (uint32_t i = 0; i < pts.size(); ++i) d.push_back({(pts[i] - q).squaredNorm(), i});
  std::sort(d.begin(), d.end());
  return d;
}
}  // namespace

class KnnVsBruteForce : public ::testing::TestWithParam<std::size_t> {};

TEST_P(KnnVsBruteForce, KnnMatches) {
  const auto pts = random_points(5000, 1);
  const geometry::KdTree tree(pts);
  const std::size_t k = GetParam();
  const auto queries = random_points(50, 2);
  for (const auto& q : queries) {
    const auto ref = brute(pts, q);
    const geometry::Neighbors nb = tree.knn(q, k);
    ASSERT_EQ(nb.indices.size(), k);
    for (std::size_t j = 0; j < k; ++j) {
      EXPECT_NEAR(nb.sq_distances_m2[j], ref[j].first, 1e-3f);
      EXPECT_NEAR((pts[nb.indices[j]] - q).squaredNorm(), ref[j].first, 1e-3f);
    }
  }
}
INSTANTIATE_TEST_SUITE_P(Sizes, KnnVsBruteForce, ::testing::Values(1, 8, 16, 64));

TEST(Knn, QueryOnTreePointIncludesItselfFirst) {
  const auto pts = random_points(1000, 3);
  const geometry::KdTree tree(pts);
  const geometry::Neighbors nb = tree.knn(pts[17], 4);
  EXPECT_EQ(nb.indices[0], 17u);
  EXPECT_EQ(nb.sq_distances_m2[0], 0.f);
  EXPECT_EQ(tree.nearest(pts[17]).first, 17u);
}

TEST(Knn, KLargerThanCloudIsClamped) {
  const auto pts = random_points(5, 4);
  const geometry::KdTree tree(pts);
  EXPECT_EQ(tree.knn(Eigen::Vector3f::Zero(), 10).indices.size(), 5u);
}

TEST(Knn, RadiusMatchesBruteForce) {
  const auto pts = random_points(5000, 5);
  const geometry::KdTree tree(pts);
  for (const auto& q : random_points(30, 6)) {
    const geometry::Neighbors nb = tree.radius(q, 3.0f);
    std::vector<uint32_t> expected;
    for (const auto& [d, i] : brute(pts, q))
      if (d < 9.0f) expected.push_back(i);
    std::vector<uint32_t> got = nb.indices;
    std::sort(got.begin(), got.end());
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(got, expected);
    EXPECT_TRUE(std::is_sorted(nb.sq_distances_m2.begin(), nb.sq_distances_m2.end()));
  }
}

TEST(Knn, BatchMatchesSingleQueriesInAnyThreadCount) {
  const auto pts = random_points(20000, 7);
  const auto queries = random_points(3000, 8);
  const geometry::KdTree tree(pts);
  std::vector<uint32_t> i1, i2;
  std::vector<float> d1, d2;
  tree.knn_batch(queries, 16, i1, d1, 1);
  tree.knn_batch(queries, 16, i2, d2, 2);
  EXPECT_EQ(i1, i2);
  EXPECT_EQ(d1, d2);
  const geometry::Neighbors nb = tree.knn(queries[123], 16);
  EXPECT_EQ(std::vector<uint32_t>(i1.begin() + 123 * 16, i1.begin() + 124 * 16), nb.indices);
  EXPECT_THROW(tree.knn_batch(queries, 20001, i1, d1), Error);
}

TEST(Knn, EmptyCloudIsAnError) {
  const std::vector<Eigen::Vector3f> none;
  EXPECT_THROW(geometry::KdTree tree(none), Error);
}
