// The training kernels (src/model/ops: pointwise_conv, batch_norm_relu, attention_pool, max_over's backward) against
// the LibTorch expressions they replace, forward + backward, at the long run's layer-1 sizes (2 pairs = 4 clouds of
// 1024 keypoints x 32 neighbours, 16-32 channels), one LibTorch thread unless told (each training rank runs one).
// Prints the time of each and the ratio, the two arms alternated within one run (the machine is shared: read the
// ratios). Usage: bench_train_ops [repetitions [threads]]
#include <malloc.h>
#include <torch/torch.h>

#include <cstdio>
#include <functional>
#include <string>

#include "hdmnet/core/timing.h"
#include "hdmnet/model/ops/attention_pool.h"
#include "hdmnet/model/ops/batch_norm_relu.h"
#include "hdmnet/model/ops/max_over.h"
#include "hdmnet/model/ops/pointwise_conv.h"

using namespace hdmnet::model;

namespace {
double time_ms(const std::function<void()>& f) {
  const auto t0 = hdmnet::SteadyClock::now();
  f();
  return hdmnet::ms_since(t0);
}

// Best of `reps` alternated runs of each arm.
void compare(const char* name, int reps, const std::function<void()>& reference, const std::function<void()>& ours) {
  reference();
  ours();
  double r = 1e30, o = 1e30;
  for (int i = 0; i < reps; ++i) {
    r = std::min(r, time_ms(reference));
    o = std::min(o, time_ms(ours));
  }
  std::printf("%-44s LibTorch %8.2f ms   ours %8.2f ms   %5.2fx\n", name, r, o, r / o);
}
}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_MAX, 0);  // as hdmnet's main: freed memory stays in the heap for reuse
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  const int reps = argc > 1 ? std::stoi(argv[1]) : 5;
  torch::set_num_threads(argc > 2 ? std::stoi(argv[2]) : 1);
  const int64_t B = 4, M = 1024, k = 32, N = M * k;
  torch::manual_seed(1);
  for (const int64_t C : {16, 32}) {
    const std::string c = " C=" + std::to_string(C);
    {  // 1x1 convolution C -> C
      const auto x = torch::randn({B, C, N}).requires_grad_(true), W = torch::randn({C, C, 1}).requires_grad_(true);
      const auto g = torch::randn({B, C, N});
      compare(("conv1d fwd+bwd" + c).c_str(), reps, [&] { torch::conv1d(x, W).backward(g); },
              [&] { ops::pointwise_conv(x, W).backward(g); });
    }
    {  // BatchNorm + ReLU
      const auto x = torch::randn({B, C, N}).requires_grad_(true), g = torch::randn({B, C, N});
      torch::nn::BatchNorm1d ref(C), ours(C);
      compare(("BatchNorm1d + ReLU fwd+bwd" + c).c_str(), reps, [&] { ref->forward(x).relu_().backward(g); },
              [&] { ops::batch_norm_relu(x, ours).backward(g); });
    }
    {  // attentive pooling over the neighbours
      const auto E = torch::randn({B, C, M, k}).requires_grad_(true);
      const auto a = torch::softmax(torch::randn({B, M, k}), -1).requires_grad_(true);
      const auto g = torch::randn({B, C, M});
      compare(("(E * a).sum(-1) fwd+bwd" + c).c_str(), reps, [&] { (E * a.unsqueeze(1)).sum(-1).backward(g); },
              [&] { ops::attention_pool(E, a).backward(g); });
    }
    {  // max over the neighbours and over the channels
      const auto x = torch::randn({B, C, M, k}).relu().requires_grad_(true);
      const auto g_k = torch::randn({B, C, M}), g_c = torch::randn({B, M, k});
      compare(("amax(-1) fwd+bwd" + c).c_str(), reps, [&] { x.amax(-1).backward(g_k); },
              [&] { ops::max_over(x, -1).backward(g_k); });
      compare(("amax(1) fwd+bwd" + c).c_str(), reps, [&] { x.amax(1).backward(g_c); },
              [&] { ops::max_over(x, 1).backward(g_c); });
    }
  }
  return 0;
}
