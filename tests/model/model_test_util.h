// Helpers for the model tests: random rotations and a finite-difference gradient check (LibTorch's C++ API has no
// gradcheck).
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <functional>

#include "hdmnet/geometry/point_cloud.h"
#include "hdmnet/model/options.h"
#include "tiny_model.h"

namespace hdmnet::model::test {

/// One cloud as a batch of one, [1, N, 3] float (a copy).
inline torch::Tensor cloud_batch(const PointCloud& c) {
  return torch::from_blob(const_cast<Eigen::Vector3f*>(c.xyz.data()), {1, static_cast<int64_t>(c.size()), 3},
                          torch::kFloat)
      .clone();
}

inline torch::Tensor random_rotations(int64_t B) {
  auto q = torch::randn({B, 4}, torch::kDouble);
  q = q / q.norm(2, 1, true);
  auto w = q.select(1, 0), x = q.select(1, 1), y = q.select(1, 2), z = q.select(1, 3);
  return torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), 2 * (x * y + z * w),
                       1 - 2 * (x * x + z * z), 2 * (y * z - x * w), 2 * (x * z - y * w), 2 * (y * z + x * w),
                       1 - 2 * (x * x + y * y)},
                      1)
      .view({B, 3, 3});
}

/// Compares the autograd gradient of sum(f(x) * v) for a random v with central differences (double precision).
inline bool finite_difference_check(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                    const torch::Tensor& x0, double eps = 1e-6, double tol = 1e-5) {
  auto x = x0.detach().clone().to(torch::kDouble).requires_grad_(true);
  const auto y = f(x);
  const auto v = torch::randn_like(y);
  const auto analytic = torch::autograd::grad({(y * v).sum()}, {x})[0];
  auto numeric = torch::zeros_like(x);
  auto flat = x.detach().clone();
  auto n = numeric.view({-1});
  for (int64_t i = 0; i < flat.numel(); ++i) {
    auto xp = flat.clone(), xm = flat.clone();
    xp.view({-1})[i] += eps;
    xm.view({-1})[i] -= eps;
    n[i] = ((f(xp) * v).sum() - (f(xm) * v).sum()).item<double>() / (2 * eps);
  }
  const double err = (analytic - numeric).abs().max().item<double>();
  const double scale = std::max(1.0, numeric.abs().max().item<double>());
  EXPECT_LT(err / scale, tol) << "analytic vs numeric gradient differ by " << err;
  return err / scale < tol;
}

}  // namespace hdmnet::model::test
