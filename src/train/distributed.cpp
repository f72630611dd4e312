#include "hdmnet/train/distributed.h"

#include <torch/torch.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <cstdlib>

#include "hdmnet/core/error.h"

namespace hdmnet::train {

struct Distributed::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

Distributed::Distributed(const std::string& addr, int port, int rank, int world_size)
    : impl_(std::make_unique<Impl>()), rank_(rank), world_size_(world_size) {
  if (world_size < 1 || rank < 0 || rank >= world_size)
    throw Error("distributed: rank " + std::to_string(rank) + " is outside a world of " + std::to_string(world_size));
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(port);
    so.isServer = rank == 0;
    so.numWorkers = world_size;
    so.timeout = std::chrono::seconds(300);
    impl_->store = c10::make_intrusive<c10d::TCPStore>(addr, so);
    auto options = c10d::ProcessGroupGloo::Options::create(std::chrono::seconds(300));
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(addr));
    options->threads = 1;
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, rank, world_size, options);
  } catch (const std::exception& e) {
    throw Error("distributed: rendezvous at " + addr + ":" + std::to_string(port) + " failed (rank " +
                std::to_string(rank) + " of " + std::to_string(world_size) + "): " + e.what());
  }
}

Distributed::~Distributed() = default;

std::unique_ptr<Distributed> Distributed::from_variables(const std::function<const char*(const char*)>& get) {
  auto parse = [](const char* name, const char* text) {
    char* end = nullptr;
    const long v = std::strtol(text, &end, 10);
    if (!*text || *end) throw Error(std::string("distributed: ") + name + "='" + text + "' is not an integer");
    return static_cast<int>(v);
  };
  const char* ws = get("WORLD_SIZE");
  if (!ws || parse("WORLD_SIZE", ws) <= 1) return nullptr;
  const char* rank = get("RANK");
  if (!rank) throw Error("distributed: WORLD_SIZE is set but RANK is not");
  const char* addr = get("MASTER_ADDR");
  const char* port = get("MASTER_PORT");
  return std::make_unique<Distributed>(addr ? addr : "127.0.0.1", port ? parse("MASTER_PORT", port) : 29500,
                                       parse("RANK", rank), parse("WORLD_SIZE", ws));
}

void Distributed::all_reduce_mean(const std::vector<torch::Tensor>& tensors) {
  if (tensors.empty()) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat_parts;
  for (const auto& t : tensors) flat_parts.push_back(t.reshape({-1}));
  std::vector<torch::Tensor> buffer = {torch::cat(flat_parts).to(torch::kCPU)};
  impl_->group->allreduce(buffer)->wait();
  buffer[0].div_(world_size_);
  int64_t offset = 0;
  for (const auto& t : tensors) {
    t.copy_(buffer[0].slice(0, offset, offset + t.numel()).view_as(t));
    offset += t.numel();
  }
}

void Distributed::broadcast_from_rank0(const std::vector<torch::Tensor>& tensors) {
  if (tensors.empty()) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat_parts;
  for (const auto& t : tensors) flat_parts.push_back(t.reshape({-1}).to(torch::kFloat));
  std::vector<torch::Tensor> buffer = {torch::cat(flat_parts).to(torch::kCPU)};
  impl_->group->broadcast(buffer)->wait();
  int64_t offset = 0;
  for (const auto& t : tensors) {
    t.copy_(buffer[0].slice(0, offset, offset + t.numel()).view_as(t));
    offset += t.numel();
  }
}

double Distributed::all_reduce_sum(double value) {
  std::vector<torch::Tensor> b = {torch::tensor({value}, torch::kDouble)};
  impl_->group->allreduce(b)->wait();
  return b[0].item<double>();
}

double Distributed::all_reduce_max(double value) {
  std::vector<torch::Tensor> b = {torch::tensor({value}, torch::kDouble)};
  c10d::AllreduceOptions o;
  o.reduceOp = c10d::ReduceOp::MAX;
  impl_->group->allreduce(b, o)->wait();
  return b[0].item<double>();
}

void Distributed::barrier() { impl_->group->barrier()->wait(); }

}  // namespace hdmnet::train
