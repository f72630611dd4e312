// Process-wide LibTorch settings, set once in `main` (no hidden global state elsewhere). Light header: no torch.
#pragma once

namespace hdmnet::model {

/// Sets LibTorch's intra-op thread count (it defaults to 1 on this class of machine) and one inter-op thread.
/// threads <= 0 = every core.
void configure_runtime(int threads);
/// LibTorch's current intra-op thread count.
int runtime_threads();

}  // namespace hdmnet::model
