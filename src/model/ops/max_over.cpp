#include "hdmnet/model/ops/max_over.h"

#include <c10/core/WrapDimMinimal.h>
#include <torch/torch.h>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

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
    // the neighbours), with the tie mask and its count in x's own type rather than amax's int64.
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
