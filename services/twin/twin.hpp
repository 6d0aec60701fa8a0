// Twin: the lockstep digital twin on Fast DDS. One DomainParticipant publishes the scenario
// (isac/scenario, durable), the world after every reset and step (isac/state, best effort),
// each UAV's observation with the adapted messages it received (isac/observation, reliable,
// keyed by UAV, one writer per UAV in partition "uav/<id>") and episode events
// (isac/episode); it takes actions (isac/action), messages
// (isac/message) and control commands (isac/control). Each step it publishes the
// observations, waits for every UAV's action (and message, when it transmits) up to the
// deadline, and steps the world model; a UAV whose agent missed the deadline hovers silent.
// The world model's channel is the relay: each receiver's adapted messages (decoded /
// detected / lost, with SINR) are what the next observation carries. Episode e is reset
// with sim::episode_world_seed(seed, e), exactly as scripted::run_scripted_episodes does.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"

namespace isac::twin {

// How a Twin runs.
struct TwinOptions {
  // DDS domain id.
  int domain = 0;
  // Run seed: episode e uses episode_world_seed(seed, e); agents agent_seed(seed, e, uav).
  uint64_t seed = 1;
  // Episodes to run; 0 = until stopped.
  long episodes = 0;
  // Longest wait for a step's actions (ms).
  int deadline_ms = 200;
  // Longest wait for every UAV's first answer of the run (ms), so that agents started
  // with (or just after) the twin play the whole first episode; 0 = plain deadline.
  int join_timeout_ms = 10000;
  // While a step waits, the observations of UAVs that have not answered are written again
  // every this many ms (0 = never): a reconnecting agent whose first observation was lost
  // (Fast DDS shared memory after a peer was killed) is served within the same step.
  int resend_ms = 250;
  // Real time: one step per episode.step_s of wall clock (the deadline is capped by it).
  bool realtime = false;
  // Fast DDS statistics DataWriters on (Fast DDS Monitor); FASTDDS_STATISTICS works too.
  bool statistics = false;
  // Participant name.
  std::string name = "isac-twin";
};

// The lockstep's totals since the twin started.
struct Counters {
  uint64_t steps = 0, episodes = 0;
  // UAV-steps hovered silent because the agent's action missed the deadline.
  uint64_t missed_actions = 0;
  // UAV-steps whose action asked to transmit but whose message missed the deadline (sent nothing).
  uint64_t missing_messages = 0;
  uint64_t accepted_actions = 0, accepted_messages = 0;
  // Malformed samples (unknown UAV, out-of-range index, NaN/inf, wrong length).
  uint64_t rejected_actions = 0, rejected_messages = 0;
  // Well-formed samples for another run, episode or step, or duplicates.
  uint64_t stale_actions = 0, stale_messages = 0;
  // Observations written again to UAVs still silent resend_ms into a step's wait.
  uint64_t resent_observations = 0;
  // DDS faults: incompatible QoS events, lost and rejected samples.
  uint64_t incompatible_qos = 0, samples_lost = 0, samples_rejected = 0;
};

// The counters as a JSON object (same names as msg::TwinCounters).
nlohmann::json to_json(const Counters& counters);

class Twin {
 public:
  // Creates the participant and every endpoint; throws std::runtime_error if DDS refuses.
  Twin(const sim::Model& model, const TwinOptions& options);
  ~Twin();
  Twin(const Twin&) = delete;
  Twin& operator=(const Twin&) = delete;

  // Runs the episodes (or until stop()); returns the finished episodes in order.
  std::vector<sim::EpisodeResult> run();
  // Makes run() return after the current step; callable from any thread.
  void stop();
  // The totals so far.
  Counters counters() const;
  // Observations published -> last answer in (ms), for every step all UAVs answered in time.
  std::vector<double> step_latencies_ms() const;
  // Per step: time to write the M observations (ms) and to step the world model (ms).
  std::vector<double> publish_ms() const;
  std::vector<double> world_step_ms() const;
  // This run's random id (every sample carries it).
  uint64_t run_id() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace isac::twin
