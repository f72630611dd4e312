#include "hdmnet/model/ops/attention_pool.h"

#include <ATen/Dispatch.h>
#include <ATen/Parallel.h>
#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

struct AttentionPool : torch::autograd::Function<AttentionPool> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& E, const torch::Tensor& a) {
    const int64_t B = E.size(0), C = E.size(1), M = E.size(2), k = E.size(3);
    auto out = torch::empty({B, C, M}, E.options());
    AT_DISPATCH_FLOATING_TYPES(E.scalar_type(), "attention_pool", [&] {
      const scalar_t *pe = E.data_ptr<scalar_t>(), *pa = a.data_ptr<scalar_t>();
      scalar_t* po = out.data_ptr<scalar_t>();
      at::parallel_for(0, B * C, 1, [&](int64_t r0, int64_t r1) {
        for (int64_t r = r0; r < r1; ++r) {
          const scalar_t* ab = pa + (r / C) * M * k;
          for (int64_t m = 0; m < M; ++m) {
            const scalar_t *e = pe + (r * M + m) * k, *w = ab + m * k;
            scalar_t s = 0;
            for (int64_t j = 0; j < k; ++j) s += e[j] * w[j];
            po[r * M + m] = s;
          }
        }
      });
    });
    ctx->save_for_backward({E, a});
    return out;
  }
  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const auto &E = saved[0], &a = saved[1];
    const auto g = grad[0].contiguous();
    const int64_t B = E.size(0), C = E.size(1), M = E.size(2), k = E.size(3);
    torch::Tensor gE, ga;
    AT_DISPATCH_FLOATING_TYPES(E.scalar_type(), "attention_pool_backward", [&] {
      const scalar_t *pe = E.data_ptr<scalar_t>(), *pa = a.data_ptr<scalar_t>(), *pg = g.data_ptr<scalar_t>();
      if (ctx->needs_input_grad(0)) {  // dL/dE[b, c, m, j] = g[b, c, m] a[b, m, j]
        gE = torch::empty_like(E);
        scalar_t* pgE = gE.data_ptr<scalar_t>();
        at::parallel_for(0, B * C, 1, [&](int64_t r0, int64_t r1) {
          for (int64_t r = r0; r < r1; ++r) {
            const scalar_t* ab = pa + (r / C) * M * k;
            for (int64_t m = 0; m < M; ++m) {
              const scalar_t gm = pg[r * M + m];
              const scalar_t* w = ab + m * k;
              scalar_t* o = pgE + (r * M + m) * k;
              for (int64_t j = 0; j < k; ++j) o[j] = gm * w[j];
            }
          }
        });
      }
      if (ctx->needs_input_grad(1)) {  // dL/da[b, m, j] = sum_c g[b, c, m] E[b, c, m, j]
        ga = torch::zeros_like(a);
        scalar_t* pga = ga.data_ptr<scalar_t>();
        constexpr int64_t kBlock = 64;  // keypoints per task: each task owns its rows of ga
        const int64_t blocks = (M + kBlock - 1) / kBlock;
        at::parallel_for(0, B * blocks, 1, [&](int64_t t0, int64_t t1) {
          for (int64_t t = t0; t < t1; ++t) {
            const int64_t b = t / blocks, m0 = (t % blocks) * kBlock, m1 = std::min(M, m0 + kBlock);
            scalar_t* o = pga + (b * M + m0) * k;
            for (int64_t c = 0; c < C; ++c) {
              const int64_t r = b * C + c;
              const scalar_t* e = pe + (r * M + m0) * k;
              const scalar_t* gr = pg + r * M;
              for (int64_t m = m0; m < m1; ++m)
                for (int64_t j = 0; j < k; ++j) o[(m - m0) * k + j] += gr[m] * e[(m - m0) * k + j];
            }
          }
        });
      }
    });
    return {gE, ga};
  }
};
}  // namespace

torch::Tensor attention_pool(const torch::Tensor& E, const torch::Tensor& a) {
  TORCH_CHECK(
      E.dim() == 4 && a.dim() == 3 && a.size(0) == E.size(0) && a.size(1) == E.size(2) && a.size(2) == E.size(3),
      "attention_pool: E should be [B, C, M, k] and a [B, M, k], got ", E.sizes(), " and ", a.sizes());
  const bool cpu = E.device().is_cpu() && a.device().is_cpu() && E.scalar_type() == a.scalar_type() &&
                   (E.scalar_type() == torch::kFloat || E.scalar_type() == torch::kDouble);
  if (!cpu) return (E * a.unsqueeze(1)).sum(-1);
  return AttentionPool::apply(E.contiguous(), a.contiguous());
}

}  // namespace hdmnet::model::ops
