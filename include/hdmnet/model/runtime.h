// LibTorch's process-wide settings. A program sets them once in `main` (configure_runtime); library code changes
// them only inside a scoped guard that restores them (no hidden global state). Light header: no torch.
#pragma once

#include <cstdint>
#include <memory>

namespace hdmnet::model {

/// Sets LibTorch's intra-op thread count (it defaults to 1 on this class of machine) and one inter-op thread.
/// threads <= 0 = every core. For `main`.
void configure_runtime(int threads);
/// LibTorch's current intra-op thread count.
int runtime_threads();

/// LibTorch's intra-op thread count set to `threads` for the guard's lifetime, then restored. threads <= 0 leaves
/// it as it is.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads);
  ~ScopedThreads();
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int previous_ = 0;
};

/// LibTorch's default CPU generator seeded with `seed` for the guard's lifetime (weight initialisation, dropout,
/// randperm draw from it), then put back in the state it had: a caller's own random stream is not disturbed.
class ScopedTorchSeed {
 public:
  explicit ScopedTorchSeed(uint64_t seed);
  ~ScopedTorchSeed();
  ScopedTorchSeed(const ScopedTorchSeed&) = delete;
  ScopedTorchSeed& operator=(const ScopedTorchSeed&) = delete;

 private:
  struct Saved;
  std::unique_ptr<Saved> saved_;
};

}  // namespace hdmnet::model
