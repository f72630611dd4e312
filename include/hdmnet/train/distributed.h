// Data-parallel training on torch's own engine: c10d ProcessGroupGloo over a TCPStore rendezvous, configured from
// the variables torchrun sets (MASTER_ADDR, MASTER_PORT, RANK, WORLD_SIZE). Light header: no c10d include.
#pragma once

#include <torch/types.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace hdmnet::train {

class Distributed {
 public:
  /// Joins the process group; rank 0 hosts the TCPStore. Throws hdmnet::Error when the rendezvous fails.
  Distributed(const std::string& master_addr, int master_port, int rank, int world_size);
  ~Distributed();
  /// The launcher's variables by name, as torchrun sets them in the environment: MASTER_ADDR (default 127.0.0.1),
  /// MASTER_PORT (default 29500), RANK, WORLD_SIZE. `get(name)` returns the value or null when unset (a program
  /// passes std::getenv; library code reads no environment). Null when WORLD_SIZE is unset or 1. Throws
  /// hdmnet::Error naming the variable that is malformed.
  static std::unique_ptr<Distributed> from_variables(const std::function<const char*(const char*)>& get);

  int rank() const { return rank_; }
  int world_size() const { return world_size_; }

  /// Sums the tensors across ranks and divides by world_size, in place (one flattened buffer per call).
  void all_reduce_mean(const std::vector<torch::Tensor>& tensors);
  /// Overwrites the tensors with rank 0's values.
  void broadcast_from_rank0(const std::vector<torch::Tensor>& tensors);
  double all_reduce_sum(double value);
  double all_reduce_max(double value);
  void barrier();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, world_size_ = 1;
};

}  // namespace hdmnet::train
