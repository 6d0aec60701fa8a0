// coverage_bounds: how far above the scripted lawnmower any swarm can get on a scenario
// (docs/results.md, "How much the lawnmower leaves"). Plays, on the scenario's own episodes:
//   1. the lawnmower with 1, 1.5, 2 and 4 times the episode's steps (the last: the share of
//      targets that can be sensed at all, the ceiling of episode coverage);
//   2. a centralised sweep: the lawnmower's strips handed out by the UAVs' start x (rank
//      order) and each strip swept from its corner nearest the UAV (knows every UAV's start,
//      so no decentralised policy is given this; an upper reference in T steps);
//   3. base-station hover: UAV m flies to base station m mod K and stays there (the
//      instantaneous-coverage reference: targets near a BS are lit strongest);
//   4. the lawnmower teachers of imitation (train.imitation replanning_lawnmower and
//      nearest_corner_lawnmower) at the baseline's lane spacing and at one lane per strip:
//      decentralised sweeps a learned policy can be taught.
// Usage: coverage_bounds CONFIG [EPISODES (500)] [SEED (2001)]; one line per row with
// coverage and instant coverage, each ± its standard error over the episodes.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "agents/scripted/scripted.hpp"
#include "agents/scripted/swarm_runner.hpp"
#include "services/sim/config.hpp"
#include "services/sim/runner.hpp"
#include "services/sim/world.hpp"

namespace {

using namespace isac;

// Waypoints of one UAV and where it is along them (the lawnmower's rule: the next waypoint
// once within half a step, turning back at either end).
struct Route {
  std::vector<std::array<double, 2>> waypoints;
  int next = 0, direction = 1;
  // The move toward the current waypoint from (x, y), advancing past reached ones.
  int move(const sim::Model& model, double x, double y) {
    const double step_m = model.config.uav.speed_mps * model.config.episode.step_s;
    const int n = static_cast<int>(waypoints.size());
    for (int guard = 0; guard < 2 * n; ++guard) {
      if (std::hypot(waypoints[next][0] - x, waypoints[next][1] - y) > step_m / 2) break;
      if (next + direction < 0 || next + direction >= n) direction = -direction;
      next = std::clamp(next + direction, 0, n - 1);
    }
    return scripted::move_toward(model, waypoints[next][0] - x, waypoints[next][1] - y);
  }
};

// The centralised sweep (row 2) or the base-station hover (row 3), for a batch of envs.
class ReferenceSwarm : public sim::BatchController {
 public:
  ReferenceSwarm(const sim::Model& model, int num_envs, bool hover)
      : model_(model),
        num_envs_(num_envs),
        hover_(hover),
        routes_(static_cast<size_t>(num_envs) * model.num_uavs),
        planned_(num_envs, 0) {}
  void reset_env(int env, uint64_t, uint64_t) override { planned_[env] = 0; }
  void act(const sim::BatchState& state, sim::BatchActions& actions) override {
    const int M = model_.num_uavs;
    for (int e = 0; e < num_envs_; ++e) {
      if (!planned_[e]) plan(state, e);
      planned_[e] = 1;
      for (int m = 0; m < M; ++m) {
        const size_t r = static_cast<size_t>(e) * M + m;
        const double* p = &state.uav_xyz[r * 3];
        actions.move[r] = routes_[r].move(model_, p[0], p[1]);
        actions.power[r] = model_.num_powers - 1;
      }
    }
  }

 private:
  // Row 3: one waypoint, the UAV's base station. Row 2: strips by start-x rank, each swept
  // lane by lane from the corner nearest the UAV.
  void plan(const sim::BatchState& state, int e) {
    const int M = model_.num_uavs;
    const double w = model_.config.area.width_m, h = model_.config.area.height_m;
    const double spacing = model_.config.baselines.lawnmower_lane_spacing_m;
    std::vector<int> order(M);
    std::iota(order.begin(), order.end(), 0);
    const auto x_of = [&](int m) { return state.uav_xyz[(static_cast<size_t>(e) * M + m) * 3]; };
    std::sort(order.begin(), order.end(), [&](int a, int b) { return x_of(a) < x_of(b); });
    for (int rank = 0; rank < M; ++rank) {
      const int m = order[rank];
      Route& route = routes_[static_cast<size_t>(e) * M + m];
      route = Route{};
      if (hover_) {
        const auto& bs = model_.config.base_stations[m % model_.num_bs];
        route.waypoints.push_back({bs.x_m, bs.y_m});
        continue;
      }
      const double* p = &state.uav_xyz[(static_cast<size_t>(e) * M + m) * 3];
      const double lo = w * rank / M, hi = w * (rank + 1) / M;
      const double y_lo = std::min(spacing / 2, h / 2), y_hi = h - y_lo;
      const bool from_left = std::abs(p[0] - lo) < std::abs(p[0] - hi);
      const bool from_bottom = std::abs(p[1] - y_lo) < std::abs(p[1] - y_hi);
      route.waypoints = scripted::sweep_waypoints(model_, lo, hi, spacing, !from_left, !from_bottom);
    }
  }
  const sim::Model& model_;
  int num_envs_;
  bool hover_;
  std::vector<Route> routes_;
  std::vector<uint8_t> planned_;
};

// Prints one row: mean ± standard error of coverage and instant coverage.
void print_row(const std::string& name, const std::vector<sim::EpisodeResult>& results) {
  const auto moments = [&](auto field) {
    double sum = 0, sq = 0;
    for (const auto& r : results) {
      sum += field(r);
      sq += field(r) * field(r);
    }
    const double n = static_cast<double>(results.size()), mean = sum / n;
    return std::array<double, 2>{mean, std::sqrt(std::max(0.0, sq / n - mean * mean) / (n - 1))};
  };
  const auto c = moments([](const sim::EpisodeResult& r) { return r.coverage; });
  const auto i = moments([](const sim::EpisodeResult& r) { return r.instant_coverage_mean; });
  std::printf("%-40s coverage %.4f ± %.4f  instant %.4f ± %.4f\n", name.c_str(), c[0], c[1], i[0], i[1]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::fprintf(stderr, "usage: coverage_bounds CONFIG [EPISODES (500)] [SEED (2001)]\n");
    return 2;
  }
  const int episodes = argc > 2 ? std::atoi(argv[2]) : 500;
  const uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 2001;
  if (episodes < 2 || episodes > 1000000) {
    std::fprintf(stderr, "coverage_bounds: EPISODES = %s: expected an integer in [2, 1000000]\n", argv[2]);
    return 2;
  }
  try {
    const sim::Config config = sim::load_config(argv[1]);
    const int steps = config.episode.max_steps;
    for (const double factor : {1.0, 1.5, 2.0, 4.0}) {
      sim::Config longer = config;
      longer.episode.max_steps = static_cast<int>(std::lround(steps * factor));
      const sim::Model model = sim::make_model(longer);
      print_row("lawnmower, " + std::to_string(longer.episode.max_steps) + " steps",
                scripted::run_scripted_episodes(model, "lawnmower", episodes, seed));
    }
    const sim::Model model = sim::make_model(config);
    for (const bool hover : {false, true}) {
      const auto make = [&](int n) { return std::make_unique<ReferenceSwarm>(model, n, hover); };
      print_row(hover ? "base-station hover" : "centralised sweep (strips by start x)",
                sim::run_batched_episodes(model, make, episodes, seed));
    }
    const double strip_m = config.area.width_m / model.num_uavs;
    for (const bool nearest : {false, true}) {
      for (const double spacing_m : {config.baselines.lawnmower_lane_spacing_m, strip_m}) {
        scripted::LawnmowerTeacher sweep;
        sweep.lane_spacing_m = spacing_m;
        sweep.from_nearest_corner = nearest;
        char name[96];
        std::snprintf(name, sizeof name, "%s lawnmower, lanes %.0f m", nearest ? "nearest-corner" : "replanning",
                      spacing_m);
        print_row(name, scripted::run_scripted_episodes(
                            model, [&] { return scripted::make_lawnmower_teacher(model, sweep); }, episodes, seed));
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coverage_bounds: %s\n", e.what());
    return 1;
  }
  return 0;
}
