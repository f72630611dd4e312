// CPU kernel of (weighted) farthest point sampling: one pass over the points per pick, batch items in parallel.
// Coordinates are copied to separate x / y / z arrays and one pass updates the distances and 8 running maxima
// with 4-wide vectors.
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <limits>
#include <vector>

#include "hdmnet/model/ops/sampling.h"

namespace hdmnet::model::ops::cpu {

namespace {
// GCC/Clang vector extensions: 4 floats (SSE2, the x86-64 baseline), two accumulators for 8 lanes.
typedef float v4f __attribute__((vector_size(16)));
typedef int32_t v4i __attribute__((vector_size(16)));
constexpr int kLanes = 8;

inline v4f load(const float* p) {
  v4f v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, v4f v) { __builtin_memcpy(p, &v, sizeof v); }

void fps_one(const float* xyz, const float* weights, int64_t n, int64_t m, int64_t* out) {
  const int64_t padded = (n + kLanes - 1) / kLanes * kLanes;
  // Padding points get weight 0 and distance -1: never picked.
  std::vector<float> x(padded, 0.f), y(padded, 0.f), z(padded, 0.f), w(padded, 0.f);
  std::vector<float> d(padded, std::numeric_limits<float>::infinity());
  for (int64_t i = 0; i < n; ++i) {
    x[i] = xyz[i * 3];
    y[i] = xyz[i * 3 + 1];
    z[i] = xyz[i * 3 + 2];
    w[i] = weights ? weights[i] : 1.f;
  }
  for (int64_t i = n; i < padded; ++i) d[i] = -1.f;
  int64_t last = 0;  // docs/design/model.md "WFPS": start at index 0
  out[0] = 0;
  for (int64_t s = 1; s < m; ++s) {
    const v4f lx = v4f{} + x[last], ly = v4f{} + y[last], lz = v4f{} + z[last];
    v4f best0 = v4f{} - 2.f, best1 = best0;
    v4i idx0 = {0, 1, 2, 3}, idx1 = {4, 5, 6, 7}, bi0 = v4i{}, bi1 = v4i{};
    for (int64_t i = 0; i < padded; i += kLanes, idx0 += kLanes, idx1 += kLanes) {
      const v4f dx0 = load(&x[i]) - lx, dy0 = load(&y[i]) - ly, dz0 = load(&z[i]) - lz;
      const v4f dx1 = load(&x[i + 4]) - lx, dy1 = load(&y[i + 4]) - ly, dz1 = load(&z[i + 4]) - lz;
      const v4f dist0 = load(&w[i]) * (dx0 * dx0 + dy0 * dy0 + dz0 * dz0);
      const v4f dist1 = load(&w[i + 4]) * (dx1 * dx1 + dy1 * dy1 + dz1 * dz1);
      const v4f old0 = load(&d[i]), old1 = load(&d[i + 4]);
      const v4f d0 = dist0 < old0 ? dist0 : old0, d1 = dist1 < old1 ? dist1 : old1;
      store(&d[i], d0);
      store(&d[i + 4], d1);
      const v4i better0 = d0 > best0, better1 = d1 > best1;  // strict: the first index of a tie wins
      best0 = better0 ? d0 : best0;
      best1 = better1 ? d1 : best1;
      bi0 = better0 ? idx0 : bi0;
      bi1 = better1 ? idx1 : bi1;
    }
    float best = -3.f;
    int32_t best_i = 0;
    for (int l = 0; l < 4; ++l) {
      // Vector elements copied out first: clang binds no reference to them.
      const float v0 = best0[l], v1 = best1[l];
      const int32_t i0 = bi0[l], i1 = bi1[l];
      for (const auto& [v, i] : {std::pair<float, int32_t>{v0, i0}, {v1, i1}})
        if (v > best || (v == best && i < best_i)) best = v, best_i = i;
    }
    out[s] = last = best_i;
  }
}
}  // namespace

torch::Tensor farthest_point_sample(const torch::Tensor& xyz, const torch::Tensor& weights, int64_t m) {
  const int64_t B = xyz.size(0), N = xyz.size(1);
  TORCH_CHECK(N < std::numeric_limits<int32_t>::max(), "farthest_point_sample: too many points");
  auto out = torch::empty({B, m}, torch::kLong);
  const float* X = xyz.data_ptr<float>();
  const float* W = weights.defined() ? weights.data_ptr<float>() : nullptr;
  int64_t* O = out.data_ptr<int64_t>();
  at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
    for (int64_t b = b0; b < b1; ++b) fps_one(X + b * N * 3, W ? W + b * N : nullptr, N, m, O + b * m);
  });
  return out;
}

}  // namespace hdmnet::model::ops::cpu
