#include "services/twin/twin.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <random>
#include <stdexcept>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/twin/validate.hpp"

namespace isac::twin {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using RC = eprosima::fastrtps::types::ReturnCode_t;

nlohmann::json to_json(const Counters& c) {
  return {{"steps", c.steps},
          {"episodes", c.episodes},
          {"missed_actions", c.missed_actions},
          {"missing_messages", c.missing_messages},
          {"accepted_actions", c.accepted_actions},
          {"accepted_messages", c.accepted_messages},
          {"rejected_actions", c.rejected_actions},
          {"rejected_messages", c.rejected_messages},
          {"stale_actions", c.stale_actions},
          {"stale_messages", c.stale_messages},
          {"resent_observations", c.resent_observations},
          {"incompatible_qos", c.incompatible_qos},
          {"samples_lost", c.samples_lost},
          {"samples_rejected", c.samples_rejected}};
}

namespace {

// Log the first few of a kind of event, then every 1000th, so a flood stays readable.
bool worth_logging(uint64_t count) { return count <= 20 || count % 1000 == 0; }

uint64_t random_run_id() {
  std::random_device rd;
  uint64_t id = 0;
  while (id == 0) id = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  return id;
}

// One UAV's answer to the open step.
struct Slot {
  bool has_action = false, has_message = false;
  int move = sim::kHoverMove, power = sim::kSilentPower;
  std::vector<float> message;
  bool complete() const { return has_action && (power == sim::kSilentPower || has_message); }
};

}  // namespace

struct Twin::Impl {
  Impl(const sim::Model& m, const TwinOptions& o)
      : model(m),
        options(o),
        run_id(random_run_id()),
        state(sim::make_batch_state(model, 1)),
        actions(sim::make_batch_actions(model, 1)),
        slots(model.num_uavs),
        answered(model.num_uavs, 0),
        scenario_listener(health, "isac/scenario writer"),
        state_listener(health, "isac/state writer"),
        observation_listener(health, "isac/observation writer"),
        episode_listener(health, "isac/episode writer"),
        action_listener(health, "isac/action reader", [this](fdds::DataReader* r) { on_actions(r); }),
        message_listener(health, "isac/message reader", [this](fdds::DataReader* r) { on_messages(r); }),
        control_listener(health, "isac/control reader", [this](fdds::DataReader* r) { on_control(r); }) {
    for (auto& s : slots) s.message.assign(model.message_size, 0.0f);
    dds::ParticipantOptions po;
    po.domain = options.domain;
    po.name = options.name;
    po.statistics = options.statistics;
    po.fresh_participant_id = true;  // a restarted twin gets a new shared-memory port
    participant = std::make_unique<dds::Participant>(po);
    scenario_writer = participant->writer(dds::Channel::kScenario, &scenario_listener);
    state_writer = participant->writer(dds::Channel::kState, &state_listener);
    for (int m = 0; m < model.num_uavs; ++m) {
      observation_writers.push_back(
          participant->writer(dds::Channel::kObservation, &observation_listener, {dds::uav_partition(m)}));
    }
    episode_writer = participant->writer(dds::Channel::kEpisode, &episode_listener);
    action_reader = participant->reader(dds::Channel::kAction, &action_listener);
    message_reader = participant->reader(dds::Channel::kMessage, &message_listener);
    control_reader = participant->reader(dds::Channel::kControl, &control_listener);
    prepare_samples();
  }

  ~Impl() {
    // Listeners must not run while members go away: delete the entities first.
    participant.reset();
  }

  void prepare_samples() {
    const int M = model.num_uavs;
    observations.resize(M);
    for (int m = 0; m < M; ++m) {
      auto& o = observations[m];
      o.uav_id(m);
      o.run_id(run_id);
      o.seed(options.seed);
      o.values().assign(model.obs_size, 0.0f);
      o.messages().resize(M - 1);
      for (auto& a : o.messages()) a.values().assign(model.message_size, 0.0f);
    }
    const auto& c = model.config;
    frame.run_id(run_id);
    frame.uavs().resize(M);
    frame.targets().resize(model.num_targets);
    frame.base_stations().resize(model.num_bs);
    for (int k = 0; k < model.num_bs; ++k) {
      auto& b = frame.base_stations()[k];
      b.id(k);
      b.position().x_m(c.base_stations[k].x_m);
      b.position().y_m(c.base_stations[k].y_m);
      b.position().z_m(c.base_stations[k].z_m);
    }
    frame.links().reserve(static_cast<size_t>(M) * (M - 1));
  }

  // ---- DDS callbacks (Fast DDS threads) ----

  void on_actions(fdds::DataReader* reader) {
    // One sample object per Fast DDS thread, reused: no construction per callback.
    thread_local isac::msg::Action a;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&a, &info) == RC::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      const Check c = check_action(model, a, key, open);
      if (c.verdict == Verdict::kRejected) {
        if (worth_logging(++counters.rejected_actions)) {
          dds::log_line("rejected action: " + c.reason + " (" + std::to_string(counters.rejected_actions) +
                        " rejected so far)");
        }
        continue;
      }
      Slot& s = slots[a.uav_id()];
      if (c.verdict == Verdict::kStale || s.has_action) {
        ++counters.stale_actions;
        if (dds::log_verbose()) {
          dds::log_line("stale action: " + (c.reason.empty() ? std::string("duplicate for the open step") : c.reason));
        }
        continue;
      }
      const bool was_complete = s.complete();
      s.has_action = true;
      s.move = a.move();
      s.power = a.power_index();
      ++counters.accepted_actions;
      note_progress(s, was_complete);
    }
  }

  void on_messages(fdds::DataReader* reader) {
    thread_local isac::msg::Message m;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == RC::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      const Check c = check_message(model, m, key, open);
      if (c.verdict == Verdict::kRejected) {
        if (worth_logging(++counters.rejected_messages)) {
          dds::log_line("rejected message: " + c.reason + " (" + std::to_string(counters.rejected_messages) +
                        " rejected so far)");
        }
        continue;
      }
      Slot& s = slots[m.sender()];
      if (c.verdict == Verdict::kStale || s.has_message) {
        ++counters.stale_messages;
        if (dds::log_verbose()) {
          dds::log_line("stale message: " + (c.reason.empty() ? std::string("duplicate for the open step") : c.reason));
        }
        continue;
      }
      const bool was_complete = s.complete();
      s.has_message = true;
      std::copy(m.values().begin(), m.values().end(), s.message.begin());
      ++counters.accepted_messages;
      note_progress(s, was_complete);
    }
  }

  // Called with mu held after a slot changed.
  void note_progress(const Slot& s, bool was_complete) {
    if (was_complete || !s.complete()) return;
    if (++complete_count == model.num_uavs) {
      all_answered_at = Clock::now();
      cv.notify_all();
    }
  }

  void on_control(fdds::DataReader* reader) {
    isac::msg::ControlEvent e;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&e, &info) == RC::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (e.run_id() != 0 && e.run_id() != run_id) continue;
      std::lock_guard<std::mutex> lock(mu);
      const std::string why = e.reason().empty() ? "" : " (" + e.reason() + ")";
      switch (e.kind()) {
        case isac::msg::CONTROL_PAUSE:
          paused = true;
          dds::log_line("paused by control" + why);
          break;
        case isac::msg::CONTROL_RESUME:
          paused = false;
          dds::log_line("resumed by control" + why);
          break;
        case isac::msg::CONTROL_STOP:
          stop_requested = true;
          dds::log_line("stop requested by control" + why);
          break;
      }
      cv.notify_all();
    }
  }

  // ---- publishing ----

  void publish_scenario() {
    isac::msg::ScenarioInfo info;
    info.run_id(run_id);
    info.seed(options.seed);
    info.config_json(model.config.source.dump());
    info.num_uavs(model.num_uavs);
    info.obs_size(model.obs_size);
    info.message_size(model.message_size);
    info.num_powers(model.num_powers);
    info.max_steps(static_cast<uint32_t>(model.config.episode.max_steps));
    info.step_s(model.config.episode.step_s);
    info.deadline_ms(static_cast<uint32_t>(options.deadline_ms));
    info.realtime(options.realtime);
    for (const auto& t : model.config.targets.models) info.rcs_model_names().push_back(t.name);
    scenario_writer->write(&info);
  }

  void publish_episode_event(isac::msg::EpisodeEventKind kind, uint32_t episode, const sim::EpisodeResult* r,
                             uint32_t missed) {
    isac::msg::EpisodeEvent e;
    e.run_id(run_id);
    e.kind(kind);
    e.episode(episode);
    e.seed(options.seed);
    e.world_seed(sim::episode_world_seed(options.seed, episode));
    if (r) {
      e.steps(static_cast<uint32_t>(r->steps));
      e.coverage(r->coverage);
      e.instant_coverage_mean(r->instant_coverage_mean);
      e.discounted_reward(r->discounted_reward);
      e.total_reward(r->total_reward);
      e.efficiency(r->efficiency);
      e.missed_actions(missed);
    }
    episode_writer->write(&e);
  }

  void publish_observations(uint32_t episode, uint32_t step) {
    const int M = model.num_uavs, s = model.message_size, as = model.adapted_size;
    for (int m = 0; m < M; ++m) {
      auto& o = observations[m];
      o.episode(episode);
      o.step(step);
      const float* obs = &state.obs[static_cast<size_t>(m) * model.obs_size];
      std::copy(obs, obs + model.obs_size, o.values().begin());
      for (int slot = 0; slot < M - 1; ++slot) {
        const float* a = &state.adapted[(static_cast<size_t>(m) * (M - 1) + slot) * as];
        auto& am = o.messages()[slot];
        const int sender = static_cast<int>(a[s + 1]);
        am.sender(sender);
        am.status(static_cast<int32_t>(a[s]));
        am.sinr_db(state.sinr_db[static_cast<size_t>(sender) * M + m]);
        std::copy(a, a + s, am.values().begin());
      }
      observation_writers[m]->write(&o);
    }
  }

  void publish_state(uint32_t episode, const Counters& totals, int missed, int missing, double latency_ms) {
    const int M = model.num_uavs, q = model.num_targets;
    frame.episode(episode);
    frame.step(static_cast<uint32_t>(state.step[0]));
    frame.done(state.done[0] != 0);
    frame.time_s(state.step[0] * model.config.episode.step_s);
    for (int m = 0; m < M; ++m) {
      auto& u = frame.uavs()[m];
      u.id(m);
      u.position().x_m(state.uav_xyz[3 * m]);
      u.position().y_m(state.uav_xyz[3 * m + 1]);
      u.position().z_m(state.uav_xyz[3 * m + 2]);
      u.move(actions.move[m]);
      u.power_index(actions.power[m]);
      u.transmitting(state.transmits[m] != 0);
      u.tx_power_dbm(state.transmits[m] ? state.tx_power_dbm[m] : 0.0);
      u.agent_answered(answered[m] != 0);
      u.sensed_count(state.sensed_count[m]);
    }
    for (int i = 0; i < q; ++i) {
      auto& t = frame.targets()[i];
      t.id(i);
      t.position().x_m(state.target_xyz[3 * i]);
      t.position().y_m(state.target_xyz[3 * i + 1]);
      t.position().z_m(state.target_xyz[3 * i + 2]);
      t.rcs_model(state.target_model[i]);
      t.rcs_dbsm(state.target_rcs_dbsm[i]);
      t.sensed_now(state.target_sensed_now[i] != 0);
      t.covered(state.covered[i] != 0);
    }
    frame.links().clear();
    isac::msg::RadioLink l;
    for (int tx = 0; tx < M; ++tx) {
      if (!state.transmits[tx]) continue;
      for (int rx = 0; rx < M; ++rx) {
        if (rx == tx) continue;
        l.tx(tx);
        l.rx(rx);
        l.sinr_db(state.sinr_db[static_cast<size_t>(tx) * M + rx]);
        l.status(static_cast<int32_t>(state.link_status[static_cast<size_t>(tx) * M + rx]));
        frame.links().push_back(l);
      }
    }
    const sim::StepMetrics& sm = state.metrics[0];
    auto& fm = frame.metrics();
    fm.reward(sm.reward);
    fm.reward_db_sum(sm.reward_db_sum);
    fm.instant_coverage(sm.instant_coverage);
    fm.episode_coverage(sm.episode_coverage);
    fm.transmitted(sm.transmitted);
    fm.decoded(sm.decoded);
    fm.detected(sm.detected);
    fm.lost(sm.lost);
    fm.sensed_links(sm.sensed_links);
    fm.missed_actions(missed);
    fm.missing_messages(missing);
    fm.step_latency_ms(latency_ms);
    auto& fc = frame.counters();
    fc.steps(totals.steps);
    fc.episodes(totals.episodes);
    fc.missed_actions(totals.missed_actions);
    fc.missing_messages(totals.missing_messages);
    fc.accepted_actions(totals.accepted_actions);
    fc.accepted_messages(totals.accepted_messages);
    fc.rejected_actions(totals.rejected_actions);
    fc.rejected_messages(totals.rejected_messages);
    fc.stale_actions(totals.stale_actions);
    fc.stale_messages(totals.stale_messages);
    fc.resent_observations(totals.resent_observations);
    fc.incompatible_qos(totals.incompatible_qos);
    fc.samples_lost(totals.samples_lost);
    fc.samples_rejected(totals.samples_rejected);
    state_writer->write(&frame);
  }

  Counters snapshot_counters() const {
    Counters c = counters;
    c.incompatible_qos = health.incompatible_qos.load();
    c.samples_lost = health.samples_lost.load();
    c.samples_rejected = health.samples_rejected.load();
    return c;
  }

  // ---- the lockstep ----

  // Waits (mu held via `lock`) while paused; false when stopped.
  bool wait_while_paused(std::unique_lock<std::mutex>& lock) {
    cv.wait(lock, [&] { return stop_requested || !paused; });
    return !stop_requested;
  }

  // Waits (mu held via `lock`) until every UAV answered, the deadline or stop; every
  // options.resend_ms writes the observations of the UAVs without an action again.
  void wait_for_answers(std::unique_lock<std::mutex>& lock, Clock::time_point deadline) {
    const int M = model.num_uavs;
    auto done = [&] { return stop_requested || complete_count == M; };
    if (options.resend_ms <= 0) {
      cv.wait_until(lock, deadline, done);
      return;
    }
    const auto every = std::chrono::milliseconds(options.resend_ms);
    while (!cv.wait_until(lock, std::min(deadline, Clock::now() + every), done) && Clock::now() < deadline) {
      std::vector<int> silent;
      for (int m = 0; m < M; ++m) {
        if (!slots[m].has_action) silent.push_back(m);
      }
      counters.resent_observations += silent.size();
      lock.unlock();
      for (int m : silent) observation_writers[m]->write(&observations[m]);
      lock.lock();
    }
  }

  // One step: observations out, answers in (or deadline), world stepped. Returns false when stopped
  // before the step could be taken.
  bool run_step(uint32_t episode, bool first_of_run, Clock::time_point& next_tick, int& missed_out) {
    const int M = model.num_uavs;
    const uint32_t step = static_cast<uint32_t>(state.step[0]);
    {
      std::unique_lock<std::mutex> lock(mu);
      if (!wait_while_paused(lock)) return false;
      key = {run_id, episode, step};
      open = true;
      complete_count = 0;
      for (auto& s : slots) {
        s.has_action = s.has_message = false;
        s.move = sim::kHoverMove;
        s.power = sim::kSilentPower;
      }
    }
    const Clock::time_point published_at = Clock::now();
    publish_observations(episode, step);
    const double publish_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - published_at).count();
    Clock::time_point deadline = published_at + std::chrono::milliseconds(options.deadline_ms);
    if (first_of_run && options.join_timeout_ms > 0) {
      deadline = published_at + std::chrono::milliseconds(options.join_timeout_ms);
    }
    if (options.realtime) {
      next_tick = std::max(next_tick, published_at) +
                  std::chrono::microseconds(static_cast<int64_t>(model.config.episode.step_s * 1e6));
      if (!first_of_run) deadline = std::min(deadline, next_tick);
    }
    int missed = 0, missing = 0;
    double latency_ms = -1;
    {
      std::unique_lock<std::mutex> lock(mu);
      wait_for_answers(lock, deadline);
      if (stop_requested && complete_count < M) {
        open = false;
        return false;
      }
      open = false;
      if (complete_count == M) {
        latency_ms = std::chrono::duration<double, std::milli>(all_answered_at - published_at).count();
        latencies.push_back(latency_ms);
      }
      for (int m = 0; m < M; ++m) {
        Slot& s = slots[m];
        answered[m] = s.has_action;
        if (!s.has_action) {
          ++missed;
          actions.move[m] = sim::kHoverMove;
          actions.power[m] = sim::kSilentPower;
          std::fill(actions.message.begin() + static_cast<long>(m) * model.message_size,
                    actions.message.begin() + static_cast<long>(m + 1) * model.message_size, 0.0f);
          continue;
        }
        actions.move[m] = s.move;
        actions.power[m] = s.power;
        if (s.power != sim::kSilentPower && !s.has_message) {
          ++missing;
          actions.power[m] = sim::kSilentPower;
        }
        std::copy(s.message.begin(), s.message.end(),
                  actions.message.begin() + static_cast<long>(m) * model.message_size);
      }
      counters.missed_actions += missed;
      counters.missing_messages += missing;
      ++counters.steps;
    }
    if (missed > 0 && (dds::log_verbose() || worth_logging(counters.missed_actions))) {
      dds::log_line("episode " + std::to_string(episode) + " step " + std::to_string(step) + ": " +
                    std::to_string(missed) + " UAV(s) missed the deadline and hovered silent");
    }
    const Clock::time_point step_started = Clock::now();
    sim::step_env(model, state, actions, 0);
    const double step_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - step_started).count();
    {
      std::lock_guard<std::mutex> lock(mu);
      publish_times.push_back(publish_took_ms);
      world_step_times.push_back(step_took_ms);
    }
    missed_out = missed;
    publish_state(episode, snapshot_counters(), missed, missing, latency_ms);
    if (options.realtime) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_until(lock, next_tick, [&] { return stop_requested; });
    }
    return true;
  }

  std::vector<sim::EpisodeResult> run() {
    std::vector<sim::EpisodeResult> results;
    publish_scenario();
    dds::log_line("run " + std::to_string(run_id) + " on domain " + std::to_string(options.domain) + ": " +
                  std::to_string(model.num_uavs) + " UAVs, " + std::to_string(model.config.episode.max_steps) +
                  " steps per episode, deadline " + std::to_string(options.deadline_ms) + " ms" +
                  (options.realtime ? ", real time" : ", as fast as agents answer"));
    bool first = true;
    Clock::time_point next_tick = Clock::now();
    for (long e = 0; options.episodes == 0 || e < options.episodes; ++e) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (stop_requested) break;
      }
      const uint32_t episode = static_cast<uint32_t>(e);
      sim::reset_env(model, state, 0, sim::episode_world_seed(options.seed, episode));
      std::fill(actions.move.begin(), actions.move.end(), sim::kHoverMove);
      std::fill(actions.power.begin(), actions.power.end(), sim::kSilentPower);
      std::fill(answered.begin(), answered.end(), 0);
      publish_episode_event(isac::msg::EPISODE_STARTED, episode, nullptr, 0);
      publish_state(episode, snapshot_counters(), 0, 0, -1);
      sim::EpisodeAccumulator acc(model.config.reward.discount);
      uint32_t missed_in_episode = 0;
      bool stopped = false;
      while (!state.done[0]) {
        int missed = 0;
        if (!run_step(episode, first, next_tick, missed)) {
          stopped = true;
          break;
        }
        first = false;
        missed_in_episode += static_cast<uint32_t>(missed);
        acc.add(state.metrics[0]);
      }
      if (stopped) {
        dds::log_line("stopped during episode " + std::to_string(episode) + " (not counted)");
        break;
      }
      const sim::EpisodeResult r = acc.result();
      results.push_back(r);
      {
        std::lock_guard<std::mutex> lock(mu);
        ++counters.episodes;
      }
      publish_episode_event(isac::msg::EPISODE_FINISHED, episode, &r, missed_in_episode);
      dds::log_line("episode " + std::to_string(episode) + ": coverage " + std::to_string(r.coverage) +
                    ", discounted reward " + std::to_string(r.discounted_reward) + ", missed " +
                    std::to_string(missed_in_episode) + " UAV-steps");
    }
    publish_episode_event(isac::msg::RUN_FINISHED, static_cast<uint32_t>(results.size()), nullptr, 0);
    episode_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 500000000u));
    return results;
  }

  const sim::Model model;
  const TwinOptions options;
  const uint64_t run_id;
  sim::BatchState state;
  sim::BatchActions actions;

  mutable std::mutex mu;
  std::condition_variable cv;
  StepKey key;
  bool open = false, paused = false, stop_requested = false;
  std::vector<Slot> slots;
  std::vector<uint8_t> answered;
  int complete_count = 0;
  Clock::time_point all_answered_at;
  Counters counters;
  std::vector<double> latencies, publish_times, world_step_times;

  std::vector<isac::msg::Observation> observations;
  isac::msg::ScenarioState frame;

  dds::DdsHealth health;
  dds::CountingWriterListener scenario_listener, state_listener, observation_listener, episode_listener;
  dds::CountingReaderListener action_listener, message_listener, control_listener;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataWriter *scenario_writer = nullptr, *state_writer = nullptr, *episode_writer = nullptr;
  // One writer per UAV, each in the UAV's partition.
  std::vector<fdds::DataWriter*> observation_writers;
  fdds::DataReader *action_reader = nullptr, *message_reader = nullptr, *control_reader = nullptr;
};

Twin::Twin(const sim::Model& model, const TwinOptions& options) {
  if (options.deadline_ms < 1) throw std::invalid_argument("deadline must be at least 1 ms");
  impl_ = std::make_unique<Impl>(model, options);
}

Twin::~Twin() = default;

std::vector<sim::EpisodeResult> Twin::run() { return impl_->run(); }

void Twin::stop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->stop_requested = true;
  impl_->cv.notify_all();
}

Counters Twin::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->snapshot_counters();
}

std::vector<double> Twin::step_latencies_ms() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->latencies;
}

std::vector<double> Twin::publish_ms() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->publish_times;
}

std::vector<double> Twin::world_step_ms() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->world_step_times;
}

uint64_t Twin::run_id() const { return impl_->run_id; }

}  // namespace isac::twin
