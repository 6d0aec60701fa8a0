// Discounted returns and GAE over the rollout buffers.
#include "services/train/returns.hpp"

namespace isac::train {

void discounted_returns(const float* rewards, int T, size_t R, double gamma, double scale, float* returns) {
  for (size_t r = 0; r < R; ++r) {
    double g = 0;
    for (int t = T - 1; t >= 0; --t)
      returns[t * R + r] = static_cast<float>(g = rewards[t * R + r] * scale + gamma * g);
  }
}

void gae_advantages(const float* rewards, const float* values, int T, size_t R, double gamma, double lambda,
                    float* advantages) {
  const double gl = gamma * lambda;
  for (size_t r = 0; r < R; ++r) {
    double a = 0;
    for (int t = T - 1; t >= 0; --t) {
      const double v_next = t + 1 < T ? values[(t + 1) * R + r] : 0.0;
      const double delta = rewards[t * R + r] + gamma * v_next - values[t * R + r];
      advantages[t * R + r] = static_cast<float>(a = delta + gl * a);
    }
  }
}

}  // namespace isac::train
