// LibTorch's process-wide settings. A program sets them once, in `main` or at a module's import (configure_runtime);
// library calls never change them, so that registrations may run from several threads at once. Light header: no
// torch.
#pragma once

#include <cstdint>
#include <memory>

namespace hdmnet::model {

/// Sets LibTorch's intra-op thread count (it may default to 1, e.g. in a container limited to a few cores) and one
/// inter-op thread. threads <= 0 = every core. For `main` or a module's import, before the first registration: a
/// thread that has already run LibTorch's work may keep the count it started with.
void configure_runtime(int threads);
/// LibTorch's current intra-op thread count.
int runtime_threads();

/// LibTorch's default CPU generator seeded with `seed` for the guard's lifetime, then put back in the state it had:
/// for a module's weight initialisation, which LibTorch draws from that generator only. Guards in several threads
/// take turns (a process-wide lock), so that each initialisation sees its own seed; hold one only while modules
/// are built.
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
