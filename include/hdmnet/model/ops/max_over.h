// Max-pooling over one dimension of a non-negative (post-ReLU) tensor: the pyramid's and the matching MLPs' maxima.
#pragma once

#include <torch/types.h>

namespace hdmnet::model::ops {

/// amax(x, dim, keepdim), with a cheaper backward for x = ReLU(...): the gradient goes to every entry equal to its
/// maximum. amax's own backward splits it among tied entries, which costs a count of the ties in int64 over the
/// whole input (the largest part of a training step's backward at layer 1); max(dim) avoids that with indices but
/// makes the forward pass 10x slower. The two gradients agree except on ties, and a ReLU output's ties are its zeros,
/// where ReLU's backward stops the gradient either way: use this only on such inputs.
torch::Tensor max_over(const torch::Tensor& x, int64_t dim, bool keepdim = false);

}  // namespace hdmnet::model::ops
