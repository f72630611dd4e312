#include "hdmnet/model/ops/max_over.h"

#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>
#include <c10/core/WrapDimMinimal.h>
#include <torch/torch.h>

#include <algorithm>
#include <vector>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// dL/dx for y = amax(x, dim): g / (number of ties) where x equals its maximum, else 0, in one pass that counts the ties
// and one that writes (amax's own backward counts them in int64 over the whole input, then divides and multiplies
// in further passes). x viewed as [outer, R, inner] with R the reduced dimension; y and g as [outer, inner].
torch::Tensor tie_split_gradient(const torch::Tensor& x, const torch::Tensor& y, const torch::Tensor& g, int64_t dim) {
  int64_t outer = 1, inner = 1;
  for (int64_t d = 0; d < dim; ++d) outer *= x.size(d);
  for (int64_t d = dim + 1; d < x.dim(); ++d) inner *= x.size(d);
  const int64_t R = x.size(dim);
  auto gx = torch::empty_like(x);
  AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "max_over_backward", [&] {
    const scalar_t *px = x.data_ptr<scalar_t>(), *py = y.data_ptr<scalar_t>(), *pg = g.data_ptr<scalar_t>();
    scalar_t* pgx = gx.data_ptr<scalar_t>();
    if (inner == 1) {  // the reduced dimension is the last: one contiguous row per output
      at::parallel_for(0, outer, 256, [&](int64_t o0, int64_t o1) {
        for (int64_t o = o0; o < o1; ++o) {
          const scalar_t *xr = px + o * R, m = py[o];
          scalar_t* gr = pgx + o * R;
          int64_t ties = 0;
          for (int64_t r = 0; r < R; ++r) ties += xr[r] == m;
          const scalar_t share = pg[o] / static_cast<scalar_t>(ties);
          for (int64_t r = 0; r < R; ++r) gr[r] = xr[r] == m ? share : scalar_t(0);
        }
      });
      return;
    }
    constexpr int64_t kBlock = 1024;  // inner positions per task
    const int64_t blocks = (inner + kBlock - 1) / kBlock;
    at::parallel_for(0, outer * blocks, 1, [&](int64_t t0, int64_t t1) {
      std::vector<scalar_t> share(kBlock);
      for (int64_t t = t0; t < t1; ++t) {
        const int64_t o = t / blocks, i0 = (t % blocks) * kBlock, n = std::min(kBlock, inner - i0);
        const scalar_t *m = py + o * inner + i0, *go = pg + o * inner + i0;
        std::fill(share.begin(), share.begin() + n, scalar_t(0));
        for (int64_t r = 0; r < R; ++r) {
          const scalar_t* xr = px + (o * R + r) * inner + i0;
          for (int64_t i = 0; i < n; ++i) share[i] += xr[i] == m[i];
        }
        for (int64_t i = 0; i < n; ++i) share[i] = go[i] / share[i];
        for (int64_t r = 0; r < R; ++r) {
          const scalar_t* xr = px + (o * R + r) * inner + i0;
          scalar_t* gr = pgx + (o * R + r) * inner + i0;
          for (int64_t i = 0; i < n; ++i) gr[i] = xr[i] == m[i] ? share[i] : scalar_t(0);
        }
      }
    });
  });
  return gx;
}

struct MaxOver : torch::autograd::Function<MaxOver> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, int64_t dim, bool keepdim) {
    auto y = x.amax(dim, keepdim);
    ctx->save_for_backward({x, y});
    ctx->saved_data["dim"] = dim;
    ctx->saved_data["keepdim"] = keepdim;
    return y;
  }
  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const int64_t dim = ctx->saved_data["dim"].toInt();
    const bool keepdim = ctx->saved_data["keepdim"].toBool();
    auto y = saved[1], g = grad[0];
    if (!keepdim) {
      y = y.unsqueeze(dim);
      g = g.unsqueeze(dim);
    }
    // amax's gradient, split evenly among tied entries (a cloud padded with repeated points has positive ties over
    // the neighbours).
    if (saved[0].device().is_cpu() &&
        (saved[0].scalar_type() == torch::kFloat || saved[0].scalar_type() == torch::kDouble))
      return {tie_split_gradient(saved[0].contiguous(), y.contiguous(), g.contiguous(), dim), torch::Tensor(),
              torch::Tensor()};
    auto mask = torch::empty_like(saved[0]);
    torch::eq_out(mask, saved[0], y);
    const auto share = g / mask.sum(dim, /*keepdim=*/true);
    return {mask.mul_(share), torch::Tensor(), torch::Tensor()};
  }
};
}  // namespace

torch::Tensor max_over(const torch::Tensor& x, int64_t dim, bool keepdim) {
  dim = c10::maybe_wrap_dim(dim, x.dim());
  if (!(torch::GradMode::is_enabled() && x.requires_grad())) return x.amax(dim, keepdim);
  return MaxOver::apply(x, dim, keepdim);
}

}  // namespace hdmnet::model::ops
