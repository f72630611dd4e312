// The tests' tiny HDMNet configuration: fast enough for many forward passes and training steps in a test on a
// loaded 2-core machine. Light header: no torch.
#pragma once

#include "hdmnet/model/options.h"

namespace hdmnet::model::test {

inline HDMNetOptions tiny_options() {
  HDMNetOptions o;
  o.num_points = 512;
  o.layers[0] = {128, 16, {8, 8, 16}, {8, 16}};
  o.layers[1] = {64, 8, {16, 16, 32}, {16, 32}};
  o.layers[2] = {32, 8, {16, 16, 32}, {16, 32}};
  o.coarse_width = 32;
  o.mask_hidden = 8;
  return o;
}

}  // namespace hdmnet::model::test
