// Kernels: the network's hand-written autograd functions and raw loops. A linear layer on
// the Eigen matrix products (differentiable when grad mode is on), the LSTM recurrence of a
// whole sequence (from zero or given states) as one autograd node (backpropagation through time with
// one weight-gradient product), and the raw float LSTM step both of them and acting use.
// Torch header; for the network's translation units only.
#pragma once

#include <torch/torch.h>

namespace isac::policy {

// x [..., in] w^T + b on the Eigen kernels, differentiable when grad mode is on.
torch::Tensor fast_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b);

// The LSTM recurrence as one autograd node: x_proj [T, B, 4s] (input projections with bias,
// gates i, f, g, o), w_hh [4s, s] -> hidden states [T, B, s], from the states h0, c0 [B, s]
// (constants: no gradient reaches them), or from zero states when they are undefined.
torch::Tensor lstm_sequence(const torch::Tensor& x_proj, const torch::Tensor& w_hh, const torch::Tensor& h0 = {},
                            const torch::Tensor& c0 = {});

// One LSTM step for b rows of size s on raw floats. On entry `gates` [b, 4s] holds the input
// projection (x W_ih^T + bias); on exit the activations i, f, g, o. Reads h_prev, c_prev
// [b, s]; writes c, tanh(c) (`tc`) and h [b, s] (c may alias c_prev and h h_prev: each value
// is read before it is written).
void lstm_step_raw(float* gates, const float* w_hh, const float* h_prev, const float* c_prev, float* c, float* tc,
                   float* h, int b, int s);

}  // namespace isac::policy
