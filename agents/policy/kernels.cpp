// The autograd kernels of the network: Eigen-backed linear layers and the fused LSTM recurrence.
#include "agents/policy/kernels.hpp"

#include <vector>

#include "agents/policy/gemm.hpp"

namespace isac::policy {

namespace {

// y = x w^T + b with the Eigen kernels: x [N, in], w [out, in], b [out].
torch::Tensor gemm_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  const torch::Tensor xc = x.contiguous(), wc = w.contiguous(), bc = b.contiguous();
  const int64_t n = xc.size(0), in = xc.size(1), out = wc.size(0);
  torch::Tensor y = torch::empty({n, out});
  gemm_abt(xc.data_ptr<float>(), wc.data_ptr<float>(), bc.data_ptr<float>(), y.data_ptr<float>(), static_cast<int>(n),
           static_cast<int>(out), static_cast<int>(in));
  return y;
}

// The same product as an autograd function, its backward on the Eigen kernels too.
struct GemmLinear : public torch::autograd::Function<GemmLinear> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, const torch::Tensor& w,
                               const torch::Tensor& b) {
    const torch::Tensor xc = x.contiguous();
    ctx->save_for_backward({xc, w});
    return gemm_linear(xc, w, b);
  }
  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor x = saved[0], w = saved[1].contiguous(), dy = grads[0].contiguous();
    const int n = static_cast<int>(x.size(0)), in = static_cast<int>(x.size(1)), out = static_cast<int>(w.size(0));
    torch::Tensor dx, dw = torch::empty({out, in});
    if (ctx->needs_input_grad(0)) {  // not for the first layers, whose inputs are data
      dx = torch::empty({n, in});
      gemm_ab(dy.data_ptr<float>(), w.data_ptr<float>(), dx.data_ptr<float>(), n, in, out);
    }
    gemm_atb(dy.data_ptr<float>(), x.data_ptr<float>(), dw.data_ptr<float>(), out, in, n);
    return {dx, dw, dy.sum(0)};
  }
};

// In-place logistic function of n floats (Torch's vectorised kernel).
void sigmoid_inplace(float* x, int64_t n) { torch::from_blob(x, {n}).sigmoid_(); }

}  // namespace

// tanh(x) is computed as 2 sigmoid(2x) - 1 (Torch's vectorised sigmoid).
void lstm_step_raw(float* gates, const float* w_hh, const float* h_prev, const float* c_prev, float* c, float* tc,
                   float* h, int b, int s) {
  gemm_abt_add(h_prev, w_hh, gates, b, 4 * s, s);
  for (int r = 0; r < b; ++r) {
    float* g = gates + static_cast<size_t>(r) * 4 * s + 2 * s;
    for (int j = 0; j < s; ++j) g[j] *= 2.0f;
  }
  sigmoid_inplace(gates, static_cast<int64_t>(b) * 4 * s);
  for (int r = 0; r < b; ++r) {
    float* a = gates + static_cast<size_t>(r) * 4 * s;
    const size_t o = static_cast<size_t>(r) * s;
    for (int j = 0; j < s; ++j) {
      const float g = 2.0f * a[2 * s + j] - 1.0f;
      a[2 * s + j] = g;
      const float cv = a[s + j] * c_prev[o + j] + a[j] * g;
      c[o + j] = cv;
      tc[o + j] = 2.0f * cv;
    }
  }
  sigmoid_inplace(tc, static_cast<int64_t>(b) * s);
  for (int r = 0; r < b; ++r) {
    const float* a = gates + static_cast<size_t>(r) * 4 * s;
    const size_t o = static_cast<size_t>(r) * s;
    for (int j = 0; j < s; ++j) {
      const float t = 2.0f * tc[o + j] - 1.0f;
      tc[o + j] = t;
      h[o + j] = a[3 * s + j] * t;
    }
  }
}

namespace {

// The LSTM recurrence over a whole sequence from zero states, as one autograd node:
// x_proj [T, B, 4s] (input projections with bias), w_hh [4s, s] -> h [T, B, s]. The backward
// pass is backpropagation through time with the gate gradients of all steps kept, so the
// weight gradient is one product over all T * B rows.
struct LstmSequence : public torch::autograd::Function<LstmSequence> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x_proj,
                               const torch::Tensor& w_hh, const torch::Tensor& h0, const torch::Tensor& c0) {
    const int t_len = static_cast<int>(x_proj.size(0)), b = static_cast<int>(x_proj.size(1));
    const int s = static_cast<int>(w_hh.size(1));
    torch::Tensor act = x_proj.contiguous().clone();
    torch::Tensor c = torch::empty({t_len, b, s}), tc = torch::empty({t_len, b, s}), h = torch::empty({t_len, b, s});
    const bool from_zero = h0.numel() == 0;  // lstm_sequence passes empty tensors for zero states
    const torch::Tensor h_start = from_zero ? torch::zeros({b, s}) : h0.detach().contiguous();
    const torch::Tensor c_start = from_zero ? torch::zeros({b, s}) : c0.detach().contiguous();
    const torch::Tensor w = w_hh.contiguous();
    const size_t gate_step = static_cast<size_t>(b) * 4 * s, step = static_cast<size_t>(b) * s;
    for (int t = 0; t < t_len; ++t) {
      const float* h_prev = t > 0 ? h.data_ptr<float>() + (t - 1) * step : h_start.data_ptr<float>();
      const float* c_prev = t > 0 ? c.data_ptr<float>() + (t - 1) * step : c_start.data_ptr<float>();
      lstm_step_raw(act.data_ptr<float>() + t * gate_step, w.data_ptr<float>(), h_prev, c_prev,
                    c.data_ptr<float>() + t * step, tc.data_ptr<float>() + t * step, h.data_ptr<float>() + t * step, b,
                    s);
    }
    ctx->saved_data["act"] = act;
    ctx->saved_data["c"] = c;
    ctx->saved_data["tc"] = tc;
    ctx->saved_data["h"] = h.clone();
    ctx->saved_data["w"] = w;
    if (!from_zero) {
      ctx->saved_data["h0"] = h_start;
      ctx->saved_data["c0"] = c_start;
    }
    return h;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const torch::Tensor act = ctx->saved_data["act"].toTensor(), c = ctx->saved_data["c"].toTensor();
    const torch::Tensor tc = ctx->saved_data["tc"].toTensor(), h = ctx->saved_data["h"].toTensor();
    const torch::Tensor w = ctx->saved_data["w"].toTensor();
    const bool from_zero = ctx->saved_data.find("h0") == ctx->saved_data.end();
    const torch::Tensor h0 = from_zero ? torch::Tensor() : ctx->saved_data["h0"].toTensor();
    const torch::Tensor c0 = from_zero ? torch::Tensor() : ctx->saved_data["c0"].toTensor();
    const int t_len = static_cast<int>(act.size(0)), b = static_cast<int>(act.size(1)), s = static_cast<int>(w.size(1));
    const torch::Tensor dh_out = grads[0].defined() ? grads[0].contiguous() : torch::zeros({t_len, b, s});
    torch::Tensor dgates = torch::empty({t_len, b, 4 * s});
    torch::Tensor dh_next = torch::zeros({b, s}), dc_next = torch::zeros({b, s});
    const size_t gate_step = static_cast<size_t>(b) * 4 * s, step = static_cast<size_t>(b) * s;
    float* dhn = dh_next.data_ptr<float>();
    float* dcn = dc_next.data_ptr<float>();
    for (int t = t_len - 1; t >= 0; --t) {
      const float* a = act.data_ptr<float>() + t * gate_step;
      const float* tcv = tc.data_ptr<float>() + t * step;
      const float* cp = t > 0 ? c.data_ptr<float>() + (t - 1) * step : (from_zero ? nullptr : c0.data_ptr<float>());
      const float* dh_t = dh_out.data_ptr<float>() + t * step;
      float* dg = dgates.data_ptr<float>() + t * gate_step;
      for (int r = 0; r < b; ++r) {
        const float* ar = a + static_cast<size_t>(r) * 4 * s;
        float* dr = dg + static_cast<size_t>(r) * 4 * s;
        const size_t o = static_cast<size_t>(r) * s;
        for (int j = 0; j < s; ++j) {
          const float i = ar[j], f = ar[s + j], g = ar[2 * s + j], og = ar[3 * s + j], tv = tcv[o + j];
          const float dh = dh_t[o + j] + dhn[o + j];
          const float dc = dcn[o + j] + dh * og * (1.0f - tv * tv);
          const float c_prev = cp != nullptr ? cp[o + j] : 0.0f;
          dr[j] = dc * g * i * (1.0f - i);
          dr[s + j] = dc * c_prev * f * (1.0f - f);
          dr[2 * s + j] = dc * i * (1.0f - g * g);
          dr[3 * s + j] = dh * tv * og * (1.0f - og);
          dcn[o + j] = dc * f;
        }
      }
      if (t > 0) gemm_ab(dg, w.data_ptr<float>(), dhn, b, s, 4 * s);
    }
    // dW = sum_t dgates_t^T h_{t-1}: one product over the rows of steps 1..T-1, and the first
    // step's against the initial states when they are not zero.
    torch::Tensor dw = torch::zeros({4 * s, s});
    if (t_len > 1) {
      gemm_atb(dgates.data_ptr<float>() + gate_step, h.data_ptr<float>(), dw.data_ptr<float>(), 4 * s, s,
               (t_len - 1) * b);
    }
    if (!from_zero) {
      torch::Tensor first = torch::empty({4 * s, s});
      gemm_atb(dgates.data_ptr<float>(), h0.data_ptr<float>(), first.data_ptr<float>(), 4 * s, s, b);
      dw += first;
    }
    // The initial states are data (the rollout's): no gradient flows into them.
    return {dgates, dw, torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor lstm_sequence(const torch::Tensor& x_proj, const torch::Tensor& w_hh, const torch::Tensor& h0,
                            const torch::Tensor& c0) {
  // Autograd records every tensor input, so zero states travel as empty (defined) tensors.
  if (!h0.defined()) return LstmSequence::apply(x_proj, w_hh, torch::empty({0}), torch::empty({0}));
  return LstmSequence::apply(x_proj, w_hh, h0, c0);
}

torch::Tensor fast_linear(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  const torch::Tensor x2 = x.reshape({-1, x.size(-1)});
  torch::Tensor y = torch::GradMode::is_enabled() ? GemmLinear::apply(x2, w, b) : gemm_linear(x2, w, b);
  if (x.dim() == 2) return y;
  std::vector<int64_t> shape(x.sizes().begin(), x.sizes().end());
  shape.back() = w.size(0);
  return y.view(shape);
}

}  // namespace isac::policy
