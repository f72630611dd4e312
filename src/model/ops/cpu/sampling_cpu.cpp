// CPU kernel of (weighted) farthest point sampling: one pass over the points per pick, batch items in parallel.
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <limits>
#include <vector>

#include "hdmnet/model/ops/sampling.h"

namespace hdmnet::model::ops::cpu {

torch::Tensor farthest_point_sample(const torch::Tensor& xyz, const torch::Tensor& weights, int64_t m) {
  const int64_t B = xyz.size(0), N = xyz.size(1);
  auto out = torch::empty({B, m}, torch::kLong);
  const float* X = xyz.data_ptr<float>();
  const float* W = weights.defined() ? weights.data_ptr<float>() : nullptr;
  int64_t* O = out.data_ptr<int64_t>();
  at::parallel_for(0, B, 1, [&](int64_t b0, int64_t b1) {
    std::vector<float> d(static_cast<std::size_t>(N));
    for (int64_t b = b0; b < b1; ++b) {
      const float* x = X + b * N * 3;
      const float* w = W ? W + b * N : nullptr;
      std::fill(d.begin(), d.end(), std::numeric_limits<float>::infinity());
      int64_t last = 0;  // spec s2: start at index 0
      O[b * m] = 0;
      for (int64_t s = 1; s < m; ++s) {
        const float lx = x[last * 3], ly = x[last * 3 + 1], lz = x[last * 3 + 2];
        float best = -1.f;
        int64_t best_i = 0;
        for (int64_t i = 0; i < N; ++i) {
          const float dx = x[i * 3] - lx, dy = x[i * 3 + 1] - ly, dz = x[i * 3 + 2] - lz;
          float dist = dx * dx + dy * dy + dz * dz;
          if (w) dist *= w[i];
          float& di = d[static_cast<std::size_t>(i)];
          if (dist < di) di = dist;
          if (di > best) {
            best = di;
            best_i = i;
          }
        }
        O[b * m + s] = last = best_i;
      }
    }
  });
  return out;
}

}  // namespace hdmnet::model::ops::cpu
