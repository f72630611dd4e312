// An untrained checkpoint (small preset, random weights, metadata "trained": false) for the tests of what the tools
// say and do without trained weights; independent of whether a shipped model is installed.
#pragma once

#include <string>

#include "hdmnet/model/checkpoint.h"
#include "hdmnet/model/options.h"

namespace hdmnet::test {

inline void write_untrained_checkpoint(const std::string& path, uint64_t seed = 1) {
  torch::manual_seed(seed);
  model::HDMNet net(model::HDMNetOptions::small());
  model::save_checkpoint(path, net, {{"trained", false}});
}

}  // namespace hdmnet::test
