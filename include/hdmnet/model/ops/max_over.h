// Max-pooling over one dimension: the pyramid's and the matching MLPs' maxima.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// amax(x, dim, keepdim) with amax's gradient (split evenly among tied entries), computed faster: amax's own
/// backward counts the ties in int64 over the whole input, then divides and multiplies in further passes (the largest
/// part of a training step's backward at layer 1); on the CPU this one counts them in one pass and writes the gradient
/// in a second (bench/bench_train_ops: about 2-3.4x faster forward + backward at layer 1's sizes). max(dim) would
/// avoid the count with indices, but its forward is 10x slower and it gives a tie's whole gradient to one entry.
torch::Tensor max_over(const torch::Tensor& x, int64_t dim, bool keepdim = false);

}  // namespace hdmnet::model::ops
