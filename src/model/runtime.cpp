#include "hdmnet/model/runtime.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <ATen/core/Generator.h>
#include <ATen/core/Tensor.h>

#include <algorithm>
#include <mutex>
#include <thread>

namespace hdmnet::model {

void configure_runtime(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);
  static std::once_flag interop_set;  // LibTorch allows setting the inter-op pool once, before first use
  std::call_once(interop_set, [] {
    try {
      at::set_num_interop_threads(1);
    } catch (const c10::Error&) {  // the program (PyTorch in the same process, say) set it first: leave it
    }
  });
}

int runtime_threads() { return at::get_num_threads(); }

namespace {
std::recursive_mutex& seed_turns() {  // recursive: a guard may be nested in one thread
  static std::recursive_mutex m;
  return m;
}
}  // namespace

struct ScopedTorchSeed::Saved {
  std::unique_lock<std::recursive_mutex> turn{seed_turns()};  // taken first, released last
  at::Tensor state;
};

ScopedTorchSeed::ScopedTorchSeed(uint64_t seed) : saved_(std::make_unique<Saved>()) {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  saved_->state = gen.get_state();
  gen.set_current_seed(seed);
}

ScopedTorchSeed::~ScopedTorchSeed() {
  at::Generator gen = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(saved_->state);
}

}  // namespace hdmnet::model
