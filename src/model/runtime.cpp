#include "hdmnet/model/runtime.h"

#include <ATen/Parallel.h>

#include <thread>

namespace hdmnet::model {

void configure_runtime(int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);
  static bool interop_set = false;  // LibTorch allows setting the inter-op pool once, before first use
  if (!interop_set) {
    at::set_num_interop_threads(1);
    interop_set = true;
  }
}

int runtime_threads() { return at::get_num_threads(); }

}  // namespace hdmnet::model
