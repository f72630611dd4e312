#include "hdmnet/model/ops/batch_norm_relu.h"

#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Sums of (x - pivot) and its square over a row, in x's type over blocks of 512 values and in double across blocks.
// The pivot (a value of the channel) keeps the variance from cancelling when the mean is large against the spread.
template <typename T>
void row_sums(const T* __restrict x, int64_t n, T pivot, double& sum, double& sum_sq) {
  constexpr int64_t kBlock = 512;
  for (int64_t start = 0; start < n; start += kBlock) {
    const int64_t end = std::min(n, start + kBlock);
    T s = 0, q = 0;
    for (int64_t i = start; i < end; ++i) {
      const T d = x[i] - pivot;
      s += d;
      q += d * d;
    }
    sum += s;
    sum_sq += q;
  }
}

// Sums of g' = (y > 0 ? gy : 0) and of g' (x - m) over a row, blocked as row_sums.
template <typename T>
void gradient_sums(const T* __restrict x, const T* __restrict y, const T* __restrict gy, int64_t n, T m, double& sum,
                   double& sum_x) {
  constexpr int64_t kBlock = 512;
  for (int64_t start = 0; start < n; start += kBlock) {
    const int64_t end = std::min(n, start + kBlock);
    T s = 0, q = 0;
    for (int64_t i = start; i < end; ++i) {
      const T gv = gy[i], g = y[i] > 0 ? gv : T(0);
      s += g;
      q += g * (x[i] - m);
    }
    sum += s;
    sum_x += q;
  }
}

// The float cases in explicit 4-wide vectors (GCC/Clang vector extensions, SSE2 on x86-64), two accumulators each:
// the compiler does not vectorise these sums by itself (it would have to reassociate them).
typedef float v4f __attribute__((vector_size(16)));
typedef int32_t v4i __attribute__((vector_size(16)));

inline v4f load4(const float* p) {
  v4f v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}

// Two sums over [0, n) in blocks of 512 values, in float within a block and in double across blocks: `eight(i, s, q)`
// adds values i..i+7 to two 4-lane accumulators each, `one(i, s, q)` adds value i of the tail.
template <typename Eight, typename One>
void blocked_sums(int64_t n, double& sum_s, double& sum_q, const Eight& eight, const One& one) {
  constexpr int64_t kBlock = 512;
  const v4f zero = {0, 0, 0, 0};
  for (int64_t start = 0; start < n; start += kBlock) {
    const int64_t end = std::min(n, start + kBlock);
    v4f sv[2] = {zero, zero}, qv[2] = {zero, zero};
    int64_t i = start;
    for (; i + 8 <= end; i += 8) eight(i, sv, qv);
    const v4f s4 = sv[0] + sv[1], q4 = qv[0] + qv[1];
    float s = s4[0] + s4[1] + s4[2] + s4[3], q = q4[0] + q4[1] + q4[2] + q4[3];
    for (; i < end; ++i) one(i, s, q);
    sum_s += s;
    sum_q += q;
  }
}

template <>
void row_sums<float>(const float* __restrict x, int64_t n, float pivot, double& sum, double& sum_sq) {
  const v4f pv = {pivot, pivot, pivot, pivot};
  blocked_sums(
      n, sum, sum_sq,
      [&](int64_t i, v4f* s, v4f* q) {
        for (int h = 0; h < 2; ++h) {
          const v4f d = load4(x + i + 4 * h) - pv;
          s[h] += d;
          q[h] += d * d;
        }
      },
      [&](int64_t i, float& s, float& q) {
        const float d = x[i] - pivot;
        s += d;
        q += d * d;
      });
}

// The mask is y > 0 as all-ones lanes, ANDed with gy.
template <>
void gradient_sums<float>(const float* __restrict x, const float* __restrict y, const float* __restrict gy, int64_t n,
                          float m, double& sum, double& sum_x) {
  const v4f zero = {0, 0, 0, 0}, mv = {m, m, m, m};
  blocked_sums(
      n, sum, sum_x,
      [&](int64_t i, v4f* s, v4f* q) {
        for (int h = 0; h < 2; ++h) {
          const v4f g = (v4f)((v4i)load4(gy + i + 4 * h) & (load4(y + i + 4 * h) > zero));
          s[h] += g;
          q[h] += g * (load4(x + i + 4 * h) - mv);
        }
      },
      [&](int64_t i, float& s, float& q) {
        const float gv = gy[i], g = y[i] > 0 ? gv : 0.f;
        s += g;
        q += g * (x[i] - m);
      });
}

// y = max(x scale + shift, 0) over a row.
template <typename T>
void normalize_relu(const T* __restrict x, T* __restrict y, int64_t n, T scale, T shift) {
  for (int64_t i = 0; i < n; ++i) y[i] = std::max(x[i] * scale + shift, T(0));
}

// gx = g' a - shift - (x - m) slope over a row, g' = (y > 0 ? gy : 0).
template <typename T>
void normalize_relu_gradient(const T* __restrict x, const T* __restrict y, const T* __restrict gy, T* __restrict gx,
                             int64_t n, T m, T a, T shift, T slope) {
  for (int64_t i = 0; i < n; ++i) {
    const T gv = gy[i], g = y[i] > 0 ? gv : T(0);
    gx[i] = g * a - shift - (x[i] - m) * slope;
  }
}

struct BatchNormRelu : torch::autograd::Function<BatchNormRelu> {
  // x [B, C, N] contiguous; gamma, beta [C]; the running statistics are updated in place (they take no gradient).
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& gamma,
                               const torch::Tensor& beta, torch::Tensor running_mean, torch::Tensor running_var,
                               double momentum, double eps) {
    const int64_t B = x.size(0), C = x.size(1), N = x.size(2), n = B * N;
    TORCH_CHECK(n > 1, "batch_norm_relu: expected more than one value per channel when training, got input of size ",
                x.sizes());
    auto y = torch::empty_like(x);
    auto mean = torch::empty({C}, x.options().dtype(torch::kDouble));
    auto invstd = torch::empty({C}, x.options().dtype(torch::kDouble));
    auto var_unbiased = torch::empty({C}, x.options().dtype(torch::kDouble));
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "batch_norm_relu", [&] {
      const scalar_t* px = x.data_ptr<scalar_t>();
      scalar_t* py = y.data_ptr<scalar_t>();
      const auto g = gamma.to(torch::kDouble), bt = beta.to(torch::kDouble);
      const double *pg = g.data_ptr<double>(), *pb = bt.data_ptr<double>();
      double *pm = mean.data_ptr<double>(), *pi = invstd.data_ptr<double>(), *pv = var_unbiased.data_ptr<double>();
      at::parallel_for(0, C, 1, [&](int64_t c0, int64_t c1) {
        for (int64_t c = c0; c < c1; ++c) {
          const scalar_t pivot = px[c * N];
          double sum = 0, sum_sq = 0;
          for (int64_t b = 0; b < B; ++b) row_sums(px + (b * C + c) * N, N, pivot, sum, sum_sq);
          const double d = sum / n, var = std::max(0.0, sum_sq / n - d * d);  // biased, as BatchNorm normalises
          const double m = pivot + d;
          pm[c] = m;
          pi[c] = 1.0 / std::sqrt(var + eps);
          pv[c] = var * n / (n - 1);  // unbiased, as BatchNorm's running variance
          const auto scale = static_cast<scalar_t>(pg[c] * pi[c]),
                     shift = static_cast<scalar_t>(pb[c] - m * pg[c] * pi[c]);
          for (int64_t b = 0; b < B; ++b) normalize_relu(px + (b * C + c) * N, py + (b * C + c) * N, N, scale, shift);
        }
      });
    });
    // In place through the data, as LibTorch's own batch norm updates them: no version bump, so that a graph which
    // saved them (a BatchNorm node of another forward) stays valid.
    TORCH_CHECK(running_mean.is_contiguous() && running_var.is_contiguous() &&
                    running_mean.scalar_type() == running_var.scalar_type(),
                "batch_norm_relu: unexpected running statistics");
    AT_DISPATCH_FLOATING_TYPES(running_mean.scalar_type(), "batch_norm_relu_running", [&] {
      scalar_t *rm = running_mean.data_ptr<scalar_t>(), *rv = running_var.data_ptr<scalar_t>();
      const double *pm = mean.data_ptr<double>(), *pv = var_unbiased.data_ptr<double>();
      for (int64_t c = 0; c < C; ++c) {
        rm[c] = static_cast<scalar_t>((1 - momentum) * rm[c] + momentum * pm[c]);
        rv[c] = static_cast<scalar_t>((1 - momentum) * rv[c] + momentum * pv[c]);
      }
    });
    ctx->save_for_backward({x, y, gamma});
    ctx->saved_data["mean"] = mean;
    ctx->saved_data["invstd"] = invstd;
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &y = saved[1], &gamma = saved[2];
    const auto mean = ctx->saved_data["mean"].toTensor(), invstd = ctx->saved_data["invstd"].toTensor();
    const auto gy = grad[0].contiguous();
    const int64_t B = x.size(0), C = x.size(1), N = x.size(2), n = B * N;
    auto gx = torch::empty_like(x);
    auto s1 = torch::empty({C}, mean.options()), s2 = torch::empty({C}, mean.options());
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "batch_norm_relu_backward", [&] {
      const scalar_t *px = x.data_ptr<scalar_t>(), *py = y.data_ptr<scalar_t>(), *pgy = gy.data_ptr<scalar_t>();
      scalar_t* pgx = gx.data_ptr<scalar_t>();
      const auto g = gamma.to(torch::kDouble);
      const double *pg = g.data_ptr<double>(), *pm = mean.data_ptr<double>(), *pi = invstd.data_ptr<double>();
      double *ps1 = s1.data_ptr<double>(), *ps2 = s2.data_ptr<double>();
      at::parallel_for(0, C, 1, [&](int64_t c0, int64_t c1) {
        for (int64_t c = c0; c < c1; ++c) {
          const auto m = static_cast<scalar_t>(pm[c]);
          // The ReLU's gradient g' = gy where y > 0; then BatchNorm's (batch statistics):
          // dx = gamma invstd (g' - mean(g') - xhat mean(g' xhat)), xhat = (x - mean) invstd.
          double sum = 0, sum_x = 0;
          for (int64_t b = 0; b < B; ++b) {
            const int64_t o = (b * C + c) * N;
            gradient_sums(px + o, py + o, pgy + o, N, m, sum, sum_x);
          }
          ps1[c] = sum;            // dL/dbeta
          ps2[c] = sum_x * pi[c];  // dL/dgamma = sum g' xhat
          const double k1 = pg[c] * pi[c];
          const auto a = static_cast<scalar_t>(k1), shift = static_cast<scalar_t>(k1 * sum / n),
                     slope = static_cast<scalar_t>(k1 * pi[c] * pi[c] * sum_x / n);
          for (int64_t b = 0; b < B; ++b) {
            const int64_t o = (b * C + c) * N;
            normalize_relu_gradient(px + o, py + o, pgy + o, pgx + o, N, m, a, shift, slope);
          }
        }
      });
    });
    return {gx,
            s2.to(gamma.scalar_type()),
            s1.to(gamma.scalar_type()),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor()};
  }
};
}  // namespace

torch::Tensor batch_norm_relu(const torch::Tensor& x, torch::nn::BatchNorm1d& norm) {
  const auto& o = norm->options;
  const bool ours = norm->is_training() && o.affine() && o.track_running_stats() && x.dim() == 3 &&
                    x.device().is_cpu() && (x.scalar_type() == torch::kFloat || x.scalar_type() == torch::kDouble) &&
                    norm->weight.scalar_type() == x.scalar_type();
  if (!ours) return norm->forward(x).relu_();  // in place: BatchNorm's backward needs its input, not its output
  // BatchNorm1d's momentum: a fixed factor, or (none) the cumulative average over the batches seen.
  double batches = 0;
  {
    const torch::NoGradGuard no_grad;
    batches = norm->num_batches_tracked.add_(1).item<double>();  // int64, or double after Module::to(kDouble)
  }
  const double momentum = o.momentum() ? *o.momentum() : 1.0 / batches;
  return BatchNormRelu::apply(x.contiguous(), norm->weight, norm->bias, norm->running_mean, norm->running_var, momentum,
                              o.eps());
}

}  // namespace hdmnet::model::ops
