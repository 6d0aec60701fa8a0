#include "services/sim/world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "services/sim/batch_buffers.hpp"
#include "services/sim/fast_math.hpp"
#include "services/sim/memory_budget.hpp"
#include "services/sim/normal_fill.hpp"
#include "services/sim/observe.hpp"
#include "services/sim/sensing.hpp"
#include "services/sim/targets.hpp"

namespace isac::sim {

namespace {

double db_to_lin(double db) { return std::exp(db * kLn10Over10); }

size_t idx(int a, int n, int b) { return static_cast<size_t>(a) * n + b; }

// Recomputes the (BS, target) gains of one environment after its targets moved.
void update_bs_target_gain(const Model& model, BatchState& s, int env) {
  const int K = model.num_bs, q = model.num_targets;
  const double min_d = model.config.sensing.min_distance_m;
  const double* t = &s.target_xyz[idx(env, q, 0) * 3];
  double* g = &s.bs_target_gain[idx(env, K * q, 0)];
  const double budget_lin = db_to_lin(model.sensing_budget_db);
  for (int k = 0; k < K; ++k) {
    const Vec3& bs = model.config.base_stations[k];
    for (int i = 0; i < q; ++i) {
      const double dx = bs.x_m - t[3 * i], dy = bs.y_m - t[3 * i + 1], dz = bs.z_m - t[3 * i + 2];
      const double d2 = std::max(dx * dx + dy * dy + dz * dz, min_d * min_d);
      // 10^((budget - 20 log10 d)/10) = 10^(budget/10) / d^2
      g[k * q + i] = budget_lin / d2;
    }
  }
}

// Most legs one target may finish within one step; only reached if waypoints coincide with
// positions (zero-length legs), which a continuous draw makes practically impossible.
constexpr int kMaxLegsPerStep = 64;

// Starts target i's next random-waypoint leg: a waypoint uniform in the target area, then a
// speed uniform in targets.speed_mps, both from the target's own generator.
void start_leg(const Model& model, BatchState& s, size_t i) {
  const TargetArea& area = model.target_area;
  const TargetsConfig& tc = model.config.targets;
  Rng& rng = s.target_rng[i];
  double* w = &s.target_waypoint_xy[i * 2];
  w[0] = rng.uniform(area.x_min_m, area.x_max_m);
  w[1] = rng.uniform(area.y_min_m, area.y_max_m);
  s.target_speed_mps[i] = rng.uniform(tc.speed_min_mps, tc.speed_max_mps);
  s.target_pause_s[i] = 0;
}

// Advances target i by `step_s` seconds of random waypoint: it flies straight at its leg's
// speed to its waypoint, waits a pause drawn in targets.pause_s there, then starts a new leg;
// time left over after an arrival or a pause is spent on what follows, within the same step.
// The altitude stays as placed.
void advance_target(const Model& model, BatchState& s, size_t i, double step_s) {
  const TargetsConfig& tc = model.config.targets;
  double* p = &s.target_xyz[i * 3];
  const double* w = &s.target_waypoint_xy[i * 2];
  double left_s = step_s;
  for (int legs = 0; left_s > 0 && legs < kMaxLegsPerStep; ++legs) {
    double& pause_s = s.target_pause_s[i];
    if (pause_s > 0) {
      const double wait_s = std::min(pause_s, left_s);
      pause_s -= wait_s;
      left_s -= wait_s;
      if (pause_s > 0) return;
      start_leg(model, s, i);
      continue;
    }
    const double speed_mps = s.target_speed_mps[i];
    double d_m = 0;
    if (!fly_toward(p, w, speed_mps * left_s, d_m)) return;
    left_s -= d_m / speed_mps;
    pause_s = s.target_rng[i].uniform(tc.pause_min_s, tc.pause_max_s);
    if (!(pause_s > 0)) start_leg(model, s, i);
  }
}

// Moves every target of one environment one step (episode.step_s) along its random waypoints,
// corridor lanes or patrol loops (targets.hpp), then recomputes the environment's (BS, target) gains.
void move_targets(const Model& model, BatchState& s, int env) {
  const int q = model.num_targets;
  if (model.config.targets.motion == TargetMotion::kRandomWaypoint) {
    for (int i = 0; i < q; ++i) advance_target(model, s, idx(env, q, i), model.config.episode.step_s);
  } else {
    for (int i = 0; i < q; ++i) advance_structured_motion(model, s, idx(env, q, i), i, model.config.episode.step_s);
  }
  update_bs_target_gain(model, s, env);
}

// Draws RCS, evaluates every sensing link, applies the resolution limit, and accumulates
// the sensing part of the metrics.
void sense(const Model& model, BatchState& s, int env, StepMetrics& metrics) {
  const int M = model.num_uavs, K = model.num_bs, q = model.num_targets, qm = model.q_max;
  const double min_d2 = model.config.sensing.min_distance_m * model.config.sensing.min_distance_m;
  Rng& rng = s.rng[env];
  double* rcs = &s.target_rcs_dbsm[idx(env, q, 0)];
  const int* tmodel = &s.target_model[idx(env, q, 0)];
  const double* g = &s.bs_target_gain[idx(env, K * q, 0)];
  const SensingScratchLayout layout = sensing_scratch_layout(K, q);
  double* scratch = &s.scratch_snr[static_cast<size_t>(env) * layout.doubles];
  double* gs = scratch + layout.gain_by_target;
  double* best = scratch + layout.best_bs_target;
  double* inv_d2 = scratch + layout.inv_d2;
  double* target_x = scratch + layout.target_x;
  double* target_y = scratch + layout.target_y;
  double* target_z = scratch + layout.target_z;
  fill_normal(rng, rcs, q);  // the q RCS draws, in target order
  double* rcs_lin = inv_d2;  // inv_d2 holds the linear RCS until the UAV loop
  for (int i = 0; i < q; ++i) {
    const TargetModel& tm = model.config.targets.models[tmodel[i]];
    rcs[i] = tm.rcs_mean_dbsm + tm.rcs_std_db * rcs[i];
    rcs_lin[i] = rcs[i] * kLn10Over10;
  }
  exp_batch(rcs_lin, rcs_lin, q);  // db_to_lin(rcs[i]), the same bits
  // gs by target: gs[i * K + k] = gain of (BS k, target i) x RCS.
  scale_gains_by_target(g, rcs_lin, K, q, gs, best);
  uint8_t* now = &s.target_sensed_now[idx(env, q, 0)];
  uint8_t* covered = &s.covered[idx(env, q, 0)];
  std::fill(now, now + q, 0);
  const double* t = &s.target_xyz[idx(env, q, 0) * 3];
  split_coordinates(t, q, target_x, target_y, target_z);
  const double threshold_db = model.config.sensing.threshold_db;
  double* env_links_db = &s.sensed_snr_db[idx(env, M, 0) * qm];
  const LinkSplitter split(K, q);
  int new_targets = 0;
  // The sensed links of each UAV, their linear SNRs for now in sensed_snr_db (the unused
  // places 1.5, any positive normal value), then all their dB values in one batch.
  for (int m = 0; m < M; ++m) {
    const double* u = &s.uav_xyz[idx(env, M, m) * 3];
    int* links = &s.sensed_link[idx(env, M, m) * qm];
    double* links_lin = env_links_db + static_cast<size_t>(m) * qm;
    const int n = sense_uav_links(gs, best, target_x, target_y, target_z, u, min_d2, K, q, model.threshold_lin, qm,
                                  inv_d2, links, links_lin);
    for (int r = n; r < qm; ++r) {
      links[r] = -1;
      links_lin[r] = 1.5;
    }
    s.sensed_count[idx(env, M, m)] = n;
  }
  log10_batch(env_links_db, env_links_db, M * qm);
  // The dB values, the targets seen, and the rewards: reward_of's sums for the two dB modes
  // accumulate in the same loop, in the same order.
  const RewardMode mode = model.config.reward.mode;
  double reward = 0, reward_db_sum = 0;
  int sensed_total = 0;
  for (int m = 0; m < M; ++m) {
    double* links_db = env_links_db + static_cast<size_t>(m) * qm;
    const int* links = &s.sensed_link[idx(env, M, m) * qm];
    const int n = s.sensed_count[idx(env, M, m)];
    double db_sum = 0, above_sum = 0;
    for (int r = 0; r < n; ++r) {
      const double v = 10.0 * links_db[r];
      links_db[r] = v;
      db_sum += v;
      above_sum += v - threshold_db;
      const int target = split.target(links[r]);
      now[target] = 1;
      new_targets += covered[target] == 0;
      covered[target] = 1;
    }
    for (int r = n; r < qm; ++r) links_db[r] = 0;
    reward += mode == RewardMode::kDbAboveThreshold ? above_sum
              : mode == RewardMode::kDbSum          ? db_sum
                                                    : reward_of(mode, links_db, n, threshold_db);
    reward_db_sum += db_sum;
    sensed_total += n;
  }
  int now_count = 0, covered_count = 0;
  for (int i = 0; i < q; ++i) {
    now_count += now[i];
    covered_count += covered[i];
  }
  metrics.new_targets = new_targets;
  switch (model.config.reward.mode) {
    case RewardMode::kNewTargets:
      metrics.reward = new_targets;
      break;
    case RewardMode::kSensedTargets:
      metrics.reward = now_count;
      break;
    default:
      metrics.reward = reward;
  }
  metrics.reward_db_sum = reward_db_sum;
  metrics.sensed_links = sensed_total;
  metrics.instant_coverage = static_cast<double>(now_count) / q;
  metrics.episode_coverage = static_cast<double>(covered_count) / q;
}

// A visitor of the buffer tables (batch_buffers.hpp) that sizes each buffer for `num_envs`
// environments, every element its initial value.
auto allocate_for(int num_envs) {
  return [envs = static_cast<size_t>(num_envs)](const char*, auto& buffer, size_t per_env, const auto& initial) {
    using Element = typename std::decay_t<decltype(buffer)>::value_type;
    buffer.assign(envs * per_env, Element(initial));
  };
}

void check_actions(const Model& model, const BatchActions& a, int num_envs) {
  const size_t n = static_cast<size_t>(num_envs) * model.num_uavs;
  if (a.move.size() < n || a.power.size() < n || a.message.size() < n * model.message_size) {
    throw std::invalid_argument("step: action buffers are smaller than envs x uavs");
  }
}

}  // namespace

double reward_of(RewardMode mode, const double* snr_db, int count, double threshold_db) {
  double r = 0;
  switch (mode) {
    case RewardMode::kDbSum:
      for (int i = 0; i < count; ++i) r += snr_db[i];
      break;
    case RewardMode::kDbAboveThreshold:
      for (int i = 0; i < count; ++i) r += snr_db[i] - threshold_db;
      break;
    case RewardMode::kLinearSnr:
      for (int i = 0; i < count; ++i) r += db_to_lin(snr_db[i]);
      break;
    case RewardMode::kSensedCount:
      r = count;
      break;
    case RewardMode::kNewTargets:
    case RewardMode::kSensedTargets:
      break;
  }
  return r;
}

Model make_model(const Config& config) {
  Model m;
  m.config = config;
  m.num_uavs = config.uav.count;
  m.num_bs = static_cast<int>(config.base_stations.size());
  m.num_targets = config.targets.count;
  m.q_max = config.uav.q_max;
  m.message_size = config.comm.message_size;
  m.num_powers = static_cast<int>(config.uav.power_levels_dbm.size());
  m.obs_size = obs_entry_offset(m.q_max);
  m.adapted_size = adapted_size_of(m.message_size);
  m.num_message_slots = std::max(m.num_uavs - 1, 0);
  if (config.comm.max_received_messages > 0) {
    m.num_message_slots = std::min(m.num_message_slots, config.comm.max_received_messages);
  }
  m.sensing_budget_db = sensing_budget_db(config.sensing, config.uav.gain_dbi);
  m.threshold_lin = db_to_lin(config.sensing.threshold_db);
  const double step = config.uav.speed_mps * config.episode.step_s;
  const double diag = step / std::sqrt(2.0);
  const double dx[kNumMoves + 1] = {step, -step, 0, 0, diag, diag, -diag, -diag, 0};
  const double dy[kNumMoves + 1] = {0, 0, step, -step, diag, -diag, diag, -diag, 0};
  std::copy(dx, dx + kNumMoves + 1, m.move_dx_m);
  std::copy(dy, dy + kNumMoves + 1, m.move_dy_m);
  m.radio = make_radio_model(config.comm, m.num_uavs, config.sensing.min_distance_m);
  double acc = 0;
  for (const auto& t : config.targets.models) m.model_cumulative_share.push_back(acc += t.share);
  m.model_cumulative_share.back() = 1.0;
  m.target_area = target_area(config);
  m.targets_move = config.targets.motion != TargetMotion::kStatic;
  return m;
}

BatchState make_batch_state(const Model& model, int num_envs) {
  if (num_envs < 1) throw std::invalid_argument("make_batch_state: num_envs must be >= 1");
  check_batch_state_fits(model, num_envs);  // refused with the memory it needs, before any allocation
  BatchState s;
  s.num_envs = num_envs;
  for_each_batch_buffer(model, s, allocate_for(num_envs));
  return s;
}

BatchActions make_batch_actions(const Model& model, int num_envs) {
  BatchActions a;
  for_each_action_buffer(model, a, allocate_for(num_envs));
  return a;
}

void reset_env(const Model& model, BatchState& s, int env, uint64_t episode_seed) {
  const Config& c = model.config;
  const int M = model.num_uavs, q = model.num_targets;
  Rng& rng = s.rng[env];
  rng.reseed(episode_seed);
  s.step[env] = 0;
  s.done[env] = 0;
  const TargetArea& area = model.target_area;
  const ClusterCentres centres = episode_cluster_centres(model, rng);
  for (int i = 0; i < q; ++i) {
    double* p = &s.target_xyz[idx(env, q, i) * 3];
    if (centres.count > 0) {
      place_in_cluster(model, centres, rng, p);
    } else {
      p[0] = rng.uniform(area.x_min_m, area.x_max_m);
      p[1] = rng.uniform(area.y_min_m, area.y_max_m);
    }
    p[2] = rng.uniform(c.targets.altitude_min_m, c.targets.altitude_max_m);
    const double u = rng.uniform();
    int tm = 0;
    while (u >= model.model_cumulative_share[tm]) ++tm;
    s.target_model[idx(env, q, i)] = tm;
    // Two draws the world stream has always made here (an earlier layout's waypoint), kept so
    // that static episodes stay bit-identical; waypoints come from the targets' own generators.
    rng.uniform();
    rng.uniform();
    if (model.targets_move) {
      s.target_rng[idx(env, q, i)].reseed(target_motion_seed(episode_seed, i));
      if (c.targets.motion == TargetMotion::kRandomWaypoint) {
        start_leg(model, s, idx(env, q, i));
      } else {
        start_structured_motion(model, s, idx(env, q, i), i);
      }
    }
  }
  for (int m = 0; m < M; ++m) {
    double* u = &s.uav_xyz[idx(env, M, m) * 3];
    if (c.uav.start == StartMode::kRandom) {
      u[0] = rng.uniform(0, c.area.width_m);
      u[1] = rng.uniform(0, c.area.height_m);
    } else {
      // Evenly on a small circle around the centre, so that no two UAVs coincide.
      const double r = 0.02 * std::min(c.area.width_m, c.area.height_m);
      const double a = 2 * M_PI * m / M;
      u[0] = 0.5 * c.area.width_m + r * std::cos(a);
      u[1] = 0.5 * c.area.height_m + r * std::sin(a);
    }
    u[2] = c.uav.altitude_m;
  }
  std::fill(&s.covered[idx(env, q, 0)], &s.covered[idx(env, q, 0)] + q, 0);
  update_bs_target_gain(model, s, env);
  StepMetrics metrics;
  sense(model, s, env, metrics);
  std::fill(&s.transmits[idx(env, M, 0)], &s.transmits[idx(env, M, 0)] + M, 0);
  std::fill(&s.link_status[idx(env, M * M, 0)], &s.link_status[idx(env, M * M, 0)] + M * M, LinkStatus::kLost);
  std::fill(&s.sinr_db[idx(env, M * M, 0)], &s.sinr_db[idx(env, M * M, 0)] + M * M,
            -std::numeric_limits<double>::infinity());
  detail::build_adapted_messages(model, s, env, nullptr);
  detail::build_observations(model, s, env);
  metrics.reward = 0;
  metrics.reward_db_sum = 0;
  s.metrics[env] = metrics;
}

void reset_all(const Model& model, BatchState& state, uint64_t seed) {
  for (int e = 0; e < state.num_envs; ++e) reset_env(model, state, e, episode_world_seed(seed, e));
}

namespace {

// Seconds since the last lap, added to one part of a StepProfile; no-op (no clock read)
// when not timed.
template <bool kTimed>
class PartTimer {
 public:
  PartTimer() {
    if constexpr (kTimed) last_ = std::chrono::steady_clock::now();
  }
  // Adds the time since the last lap to `part_s`.
  void lap([[maybe_unused]] double& part_s) {
    if constexpr (kTimed) {
      const auto now = std::chrono::steady_clock::now();
      part_s += std::chrono::duration<double>(now - last_).count();
      last_ = now;
    }
  }

 private:
  std::chrono::steady_clock::time_point last_{};
};

// step_env, its parts timed into `profile` when kTimed.
template <bool kTimed>
void step_env_parts(const Model& model, BatchState& s, const BatchActions& actions, int env,
                    [[maybe_unused]] StepProfile* profile) {
  PartTimer<kTimed> timer;
  [[maybe_unused]] double unused_s = 0;
  double& move_s = kTimed ? profile->move_s : unused_s;
  double& sensing_s = kTimed ? profile->sensing_s : unused_s;
  double& radio_s = kTimed ? profile->radio_s : unused_s;
  double& messages_s = kTimed ? profile->messages_s : unused_s;
  double& observations_s = kTimed ? profile->observations_s : unused_s;
  check_actions(model, actions, s.num_envs);
  if (s.done[env]) return;
  const Config& c = model.config;
  const int M = model.num_uavs;
  // Validate the whole action set first, so a bad one leaves the state untouched.
  for (int m = 0; m < M; ++m) {
    const int mv = actions.move[idx(env, M, m)], pw = actions.power[idx(env, M, m)];
    if (mv < 0 || mv > kHoverMove) {
      throw std::invalid_argument("step: env " + std::to_string(env) + " uav " + std::to_string(m) + ": move " +
                                  std::to_string(mv) + " is out of range [0, 8]");
    }
    if (pw < kSilentPower || pw >= model.num_powers) {
      throw std::invalid_argument("step: env " + std::to_string(env) + " uav " + std::to_string(m) + ": power index " +
                                  std::to_string(pw) + " is out of range [-1, " + std::to_string(model.num_powers - 1) +
                                  "]");
    }
  }
  // 1. Move, clipped to the area.
  for (int m = 0; m < M; ++m) {
    double* u = &s.uav_xyz[idx(env, M, m) * 3];
    const int mv = actions.move[idx(env, M, m)];
    u[0] = std::clamp(u[0] + model.move_dx_m[mv], 0.0, c.area.width_m);
    u[1] = std::clamp(u[1] + model.move_dy_m[mv], 0.0, c.area.height_m);
  }
  if (model.targets_move) move_targets(model, s, env);
  timer.lap(move_s);
  // 2. Sense.
  StepMetrics metrics;
  sense(model, s, env, metrics);
  timer.lap(sensing_s);
  // 3. Radio: every UAV that chose a power transmits its message.
  double* shadow = &s.shadowing_db[idx(env, M * M, 0)];
  // M - 1 draws per sender in receiver order, j = m skipped: all M (M - 1) in one fill at the
  // front of the M x M array, then spread to their places from the back (a draw only moves
  // forward, so none is overwritten before it moves), the diagonal 0.
  fill_normal(s.rng[env], shadow, M * (M - 1));
  for (int m = M - 1; m >= 0; --m) {
    const double* row_draws = shadow + static_cast<size_t>(m) * (M - 1);
    double* row = shadow + static_cast<size_t>(m) * M;
    for (int j = M - 1; j >= 0; --j) row[j] = j == m ? 0.0 : c.comm.shadowing_std_db * row_draws[j < m ? j : j - 1];
  }
  for (int m = 0; m < M; ++m) {
    const int pw = actions.power[idx(env, M, m)];
    s.transmits[idx(env, M, m)] = pw != kSilentPower;
    s.tx_power_dbm[idx(env, M, m)] =
        pw == kSilentPower ? -std::numeric_limits<double>::infinity() : c.uav.power_levels_dbm[pw];
  }
  evaluate_radio(model.radio, &s.uav_xyz[idx(env, M, 0) * 3], &s.tx_power_dbm[idx(env, M, 0)],
                 &s.transmits[idx(env, M, 0)], shadow, &s.scratch_rx_mw[env * radio_scratch_doubles(M)],
                 &s.sinr_db[idx(env, M * M, 0)], &s.link_status[idx(env, M * M, 0)]);
  // Statuses of the transmitted links, counted without a branch per link (lost -1, detected
  // 0, decoded 1); the diagonal entry of a sender's row is left out.
  for (int m = 0; m < M; ++m) {
    if (!s.transmits[idx(env, M, m)]) continue;
    const LinkStatus* row = &s.link_status[idx(env, M * M, m * M)];
    int decoded = 0, detected = 0;
    for (int j = 0; j < M; ++j) {
      const int st = static_cast<int>(row[j]);
      decoded += st == 1 ? 1 : 0;
      detected += st == 0 ? 1 : 0;
    }
    const int own = static_cast<int>(row[m]);
    decoded -= own == 1 ? 1 : 0;
    detected -= own == 0 ? 1 : 0;
    metrics.transmitted += M - 1;
    metrics.decoded += decoded;
    metrics.detected += detected;
    metrics.lost += M - 1 - decoded - detected;
  }
  timer.lap(radio_s);
  // 4. What each UAV will see next.
  detail::build_adapted_messages(model, s, env, actions.message.data());
  timer.lap(messages_s);
  detail::build_observations(model, s, env);
  timer.lap(observations_s);
  if constexpr (kTimed) ++profile->env_steps;
  s.metrics[env] = metrics;
  // done is 0 here (a done environment returned above). It is written only when the episode
  // ends: the flags of 64 environments share one cache line, which threads stepping
  // neighbouring environments would otherwise take from each other at every step.
  if (++s.step[env] >= c.episode.max_steps) s.done[env] = 1;
}

}  // namespace

void step_env(const Model& model, BatchState& s, const BatchActions& actions, int env) {
  step_env_parts<false>(model, s, actions, env, nullptr);
}

void step_env_profiled(const Model& model, BatchState& s, const BatchActions& actions, int env, StepProfile& profile) {
  if (s.done[env]) return;
  step_env_parts<true>(model, s, actions, env, &profile);
}

void step(const Model& model, BatchState& state, const BatchActions& actions) {
  for (int e = 0; e < state.num_envs; ++e) step_env(model, state, actions, e);
}

}  // namespace isac::sim
