#include "hdmnet/model/ops/pointwise_conv.h"

#include <ATen/Parallel.h>
#include <ATen/ThreadLocalState.h>
#include <torch/torch.h>

#include <algorithm>
#include <vector>

namespace hdmnet::model::ops {

namespace {
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

bool cpu_floating(const torch::Tensor& t) {
  return t.device().is_cpu() && (t.scalar_type() == torch::kFloat || t.scalar_type() == torch::kDouble);
}

// one(b) for every cloud b = 0..n-1. With at least as many clouds as threads, one cloud per thread, each product
// single-threaded (as LibTorch's own non-oneDNN convolution does): for these narrow products a threaded BLAS call costs
// more in synchronisation than it gains. Otherwise the clouds one after the other, BLAS threading each.
template <typename F>
void for_each_cloud(int64_t n, const F& one) {
  if (n < at::get_num_threads()) {
    for (int64_t b = 0; b < n; ++b) one(b);
    return;
  }
  const at::ThreadLocalState caller;  // inference mode and grad mode do not pass to OpenMP's threads by themselves
  at::parallel_for(0, n, 1, [&](int64_t begin, int64_t end) {
    const at::ThreadLocalStateGuard same_mode(caller);
    for (int64_t b = begin; b < end; ++b) one(b);
  });
}

// out[b] = W x[b] (+ bias) for every cloud b.
torch::Tensor products(const torch::Tensor& x, const torch::Tensor& W, const torch::Tensor& bias) {
  const auto X = x.contiguous();
  auto out = torch::empty({X.size(0), W.size(0), X.size(2)}, X.options());
  for_each_cloud(X.size(0), [&](int64_t b) {
    auto y = out[b];
    if (bias.defined())
      torch::addmm_out(y, bias.view({-1, 1}), W, X[b]);
    else
      torch::mm_out(y, W, X[b]);
  });
  return out;
}

// g[b] x[b]^T for every cloud b, [B, C_out, C_in]. (torch::bmm with two LibTorch threads ran this shape, a reduction
// over all points into a small matrix, about 10x slower.)
torch::Tensor per_cloud_weight_gradients(const torch::Tensor& g, const torch::Tensor& x) {
  const auto X = x.contiguous();
  auto out = torch::empty({g.size(0), g.size(1), X.size(1)}, g.options());
  for_each_cloud(g.size(0), [&](int64_t b) {
    auto y = out[b];
    torch::mm_out(y, g[b], X[b].t());
  });
  return out;
}

// Two forwards, with and without a bias: an undefined tensor cannot be an autograd Function's input.
struct PointwiseConv : torch::autograd::Function<PointwiseConv> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& weight) {
    ctx->save_for_backward({x, weight});
    ctx->saved_data["has_bias"] = false;
    return products(x, weight.squeeze(2), torch::Tensor());
  }
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& weight,
                               const torch::Tensor& bias) {
    ctx->save_for_backward({x, weight});
    ctx->saved_data["has_bias"] = true;
    return products(x, weight.squeeze(2), bias);
  }
  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const auto& x = saved[0];
    const auto& weight = saved[1];
    const auto g = grad[0].contiguous();  // [B, C_out, N]
    torch::Tensor gx, gw;
    // dL/dx[b] = W^T g[b]; dL/dW = sum_b g[b] x[b]^T; dL/dbias = sum over clouds and points of g.
    if (ctx->needs_input_grad(0)) gx = products(g, weight.squeeze(2).t(), torch::Tensor());
    if (ctx->needs_input_grad(1)) gw = per_cloud_weight_gradients(g, x).sum(0).unsqueeze(2);
    if (!ctx->saved_data["has_bias"].toBool()) return {gx, gw};
    return {gx, gw, ctx->needs_input_grad(2) ? g.sum(std::vector<int64_t>{0, 2}) : torch::Tensor()};
  }
};
}  // namespace

torch::Tensor pointwise_conv(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const bool shapes = x.dim() == 3 && weight.dim() == 3 && weight.size(2) == 1 && weight.size(1) == x.size(1) &&
                      cpu_floating(x) && weight.scalar_type() == x.scalar_type() &&
                      (!bias.defined() || bias.scalar_type() == x.scalar_type());
  const bool wants_grad = torch::GradMode::is_enabled() &&
                          (x.requires_grad() || weight.requires_grad() || (bias.defined() && bias.requires_grad()));
  if (shapes && wants_grad)
    return bias.defined() ? PointwiseConv::apply(x, weight, bias) : PointwiseConv::apply(x, weight);
  constexpr int64_t kMaxBlasOutChannels = 64;
  const bool blas = shapes && !wants_grad && x.scalar_type() == torch::kFloat &&
                    weight.size(0) <= kMaxBlasOutChannels && x.size(0) >= std::max(2, at::get_num_threads());
  if (!blas) return torch::conv1d(x, weight, bias);
  return products(x, weight.squeeze(2), bias);
}

}  // namespace hdmnet::model::ops
