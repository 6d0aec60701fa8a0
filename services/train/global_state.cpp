// The centralised critic's global state, built from a batch's state.
#include "services/train/global_state.hpp"

#include <algorithm>
#include <vector>

namespace isac::train {

size_t global_state_size(const sim::Model& model, int grid) {
  return 3 * static_cast<size_t>(model.num_uavs) + 2 * static_cast<size_t>(grid) * grid + 2;
}

namespace {

// The cell of a point on a grid x grid partition of the area.
int cell_of(const sim::Config& c, double x_m, double y_m, int grid) {
  const int cx = std::clamp(static_cast<int>(x_m / c.area.width_m * grid), 0, grid - 1);
  const int cy = std::clamp(static_cast<int>(y_m / c.area.height_m * grid), 0, grid - 1);
  return cy * grid + cx;
}

}  // namespace

void write_global_state(const sim::Model& model, const sim::BatchState& state, int env, int step, int steps, int grid,
                        float* out) {
  const sim::Config& c = model.config;
  const int M = model.num_uavs, q = model.num_targets, cells = grid * grid;
  const size_t row_size = global_state_size(model, grid);
  const double p_min = c.uav.power_levels_dbm.front(), p_max = c.uav.power_levels_dbm.back();
  // The UAV part of every row: (x, y, power) of UAV m.
  std::vector<float> uav(static_cast<size_t>(3) * M);
  for (int m = 0; m < M; ++m) {
    const size_t u = static_cast<size_t>(env) * M + m;
    uav[3 * m] = static_cast<float>(state.uav_xyz[3 * u] / c.area.width_m);
    uav[3 * m + 1] = static_cast<float>(state.uav_xyz[3 * u + 1] / c.area.height_m);
    const bool sends = state.transmits[u] != 0;
    uav[3 * m + 2] =
        !sends ? -1.0f : static_cast<float>(p_max > p_min ? (state.tx_power_dbm[u] - p_min) / (p_max - p_min) : 1.0);
  }
  // The grids and the scalars, the same in every row.
  std::vector<float> shared(static_cast<size_t>(2) * cells + 2, 0.0f);
  const float per_target = q > 0 ? static_cast<float>(cells) / q : 0.0f;
  int covered = 0;
  for (int i = 0; i < q; ++i) {
    const size_t k = static_cast<size_t>(env) * q + i;
    const int cell = cell_of(c, state.target_xyz[3 * k], state.target_xyz[3 * k + 1], grid);
    const bool seen = state.covered[k] != 0;
    covered += seen ? 1 : 0;
    if (!seen) shared[cell] += per_target;
    shared[cells + cell] += per_target;
  }
  shared[2 * cells] = q > 0 ? static_cast<float>(covered) / q : 0.0f;
  shared[2 * cells + 1] = steps > 0 ? static_cast<float>(step) / steps : 0.0f;
  for (int m = 0; m < M; ++m) {
    float* row = out + static_cast<size_t>(m) * row_size;
    // Own values first, then the others in index order.
    std::copy(&uav[3 * m], &uav[3 * m] + 3, row);
    float* next = row + 3;
    for (int j = 0; j < M; ++j) {
      if (j == m) continue;
      next = std::copy(&uav[3 * j], &uav[3 * j] + 3, next);
    }
    std::copy(shared.begin(), shared.end(), next);
  }
}

}  // namespace isac::train
