// The tail of a GraphTransformer layer that updates every node (not the last layer):
//   y = relu(product + bias, plus message on each graph's first N rows)
// product [B,V,d] (the update's x Wᵀ), bias [d], message [B,N,d] -> y [B,V,d], written in place
// into product (as LibTorch's add_s and relu_ did; product's own backward must not need it, as a
// matmul's does not). LibTorch ran it
// as three passes over [B,V,d] (the bias's add_, the message's add_ into a narrow view, relu_) and
// two more in the backward (threshold_backward and CopySlices' clone of the whole gradient);
// here one pass each way. The same operations per element in the same order ((product + bias) +
// message, then LibTorch's ReLU; its backward's mask; the bias gradient by at::sum_to as autograd
// reduces a broadcast), so the same bits.
#pragma once

#include <torch/torch.h>

namespace smarl::models {

torch::Tensor bias_message_relu_(torch::Tensor& product, const torch::Tensor& bias,
                                 const torch::Tensor& message);

}  // namespace smarl::models
