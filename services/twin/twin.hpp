// Twin: the lockstep digital twin on Fast DDS. One DomainParticipant publishes the scenario
// (isac/scenario, durable), the world after every reset and step (isac/state, best effort),
// each UAV's observation with the adapted messages it received (isac/observation, reliable,
// keyed by UAV, one writer per UAV in partition "uav/<id>") and episode events
// (isac/episode), and its mode (isac/twin_mode: running, paused, stopping; durable); it takes
// actions (isac/action), messages (isac/message) and control commands (isac/control); with TwinOptions::batched_samples
// the observations and answers travel as one sample per step (and agent) instead. It refuses a domain that another twin
// claims (the host-wide DomainLock, and over DDS a live twin's isac/twin_mode that is not stopping), and counts
// (foreign_twins) twins that appear while it runs. Each step it publishes the observations, waits for every UAV's
// action (and message, when it transmits) up to the deadline, and steps the world model; a UAV whose agent missed the
// deadline hovers silent. The world model's channel is the relay: each receiver's adapted messages (decoded / detected
// / lost, with SINR) are what the next observation carries. Episode e is reset with sim::episode_world_seed(seed, e),
// exactly as scripted::run_scripted_episodes does.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "isac_idl/isac.h"
#include "services/dds/settings.hpp"
#include "services/sim/episode_stats.hpp"
#include "services/sim/world.hpp"
#include "services/twin/histogram.hpp"
#include "services/twin/lockstep.hpp"
#include "services/twin/policy_offer.hpp"

namespace isac::twin {

// One finished episode, as the loop reports it (TwinOptions::on_episode).
struct FinishedEpisode {
  uint64_t run_id = 0;
  uint32_t episode = 0;
  // The run seed it was played with and the world seed it was reset with.
  uint64_t seed = 0, world_seed = 0;
  sim::EpisodeResult result;
  // UAV-steps whose agent missed the deadline.
  uint32_t missed_actions = 0;
};

// What the loop last published, a consistent copy for readers on other threads.
struct TwinSnapshot {
  uint64_t run_id = 0;
  // The run seed episodes are played with now.
  uint64_t seed = 0;
  // Paused (waiting for resume, start or step), stop requested, run() returned.
  bool paused = false, stopping = false, finished = false;
  // The episode and the step it plays next.
  uint32_t episode = 0, step = 0;
  // UAVs whose action came in the last step taken.
  std::vector<int> matched_uavs;
  // The last isac/state sample (with TwinOptions::keep_state; null before the first).
  std::shared_ptr<const isac::msg::ScenarioState> state;
  // The checkpoint offered on isac/policy (null: the agents' own policies), the episode it
  // plays from, and whether the agents confirmed it for that episode.
  std::shared_ptr<const PolicyCheckpoint> policy;
  uint32_t policy_from_episode = 0;
  bool policy_confirmed = false;
};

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
  // every this many ms (0 = never): an agent that joins while the step waits (a restarted
  // agent before the twin matched it) is served within the same step.
  int resend_ms = 250;
  // Real time: one step per episode.step_s of wall clock (the deadline is capped by it).
  bool realtime = false;
  // Fast DDS statistics DataWriters on (Fast DDS Monitor); FASTDDS_STATISTICS works too.
  bool statistics = false;
  // Batched samples: every UAV's observation of a step in one isac/observation_batch sample,
  // answers taken from isac/answer_batch (one sample per agent and step) instead of the
  // per-UAV isac/observation, isac/action and isac/message (the default, which monitors read).
  // Agents follow the twin's mode (ScenarioInfo.batched_samples) on their own.
  bool batched_samples = false;
  // Participant name.
  std::string name = "isac-twin";
  // The run's label (the summary's `policy`), sent in isac/scenario to name the run.
  std::string label = "dds";
  // How long run() first listens on isac/twin_mode (durable) for another live twin's claim
  // on the domain (ms, from construction); one found makes run() throw instead of serving.
  // 0 = no check at all (no wait, and no domain lock even with lock_dir).
  int discovery_ms = 1000;
  // Folder of the host-wide domain locks (DomainLock: isac-twin-domain-<d>.lock), taken by
  // the constructor, which throws when another twin on this host holds it; empty = no lock.
  std::string lock_dir;
  // Fast DDS's shared-memory transport beside UDP (dds::ParticipantOptions::shared_memory).
  bool shared_memory = false;
  // The deployment's DDS settings (transports, heartbeat, discovery servers, security), which
  // the program's main fills (services/cli/dds_environment); the defaults stay on loopback.
  dds::DdsSettings dds{};
  // Start paused: the first step waits for a start, resume or step command.
  bool start_paused = false;
  // Keep a copy of every published state for snapshot() (the HTTP API's GET /api/v1/state).
  bool keep_state = false;
  // Called from run()'s thread after each finished episode (e.g. to record it).
  std::function<void(const FinishedEpisode&)> on_episode;
  // A checkpoint offered to the agents on isac/policy from the run's first episode (null:
  // the agents play their own policies).
  std::shared_ptr<const PolicyCheckpoint> policy;
  // Longest wait at the start of an episode for the agents to confirm an offered checkpoint
  // (ms); after it the episode starts anyway and the log names the UAVs not confirmed.
  int policy_wait_ms = 30000;
  // Called from run()'s thread after each published isac/state sample (every reset and step)
  // with a copy of it (the one snapshot() serves with keep_state); it must not wait on anything.
  std::function<void(const std::shared_ptr<const isac::msg::ScenarioState>&)> on_state;
};

// What the twin measured since it started, in fixed memory: per step, observations
// published -> last answer in (ms, steps all UAVs answered in time), the time to write the M
// observations (ms) and to step the world model (ms).
struct TwinTimings {
  DurationHistogram step_latency_ms, publish_ms, world_step_ms;
};

class Twin {
 public:
  // Creates the participant and every endpoint; throws std::runtime_error if DDS refuses.
  Twin(const sim::Model& model, const TwinOptions& options);
  ~Twin();
  Twin(const Twin&) = delete;
  Twin& operator=(const Twin&) = delete;

  // Runs the episodes (or until stop()); returns the finished episodes in order. Throws
  // std::runtime_error, naming the other run, when another twin's run is on the domain.
  std::vector<sim::EpisodeResult> run();
  // Makes run() return after the current step; callable from any thread.
  void stop();
  // Makes run() return when the current episode ends (e.g. to start a new run with another
  // scenario); callable from any thread.
  void end_after_episode();
  // The totals so far (the lockstep's and the DDS faults), as published in isac/state.
  isac::msg::TwinCounters counters() const;
  // The timings so far.
  TwinTimings timings() const;
  // This run's random id (every sample carries it).
  uint64_t run_id() const;
  // Queues `command` for the loop; returns why it cannot apply (empty when accepted).
  std::string command(const TwinCommand& command);
  // Where the loop is now.
  TwinSnapshot snapshot() const;
  // Offers `checkpoint` (not null) to the agents on isac/policy for the next episode, which
  // waits until they confirm it (options.policy_wait_ms at most); returns that episode.
  uint32_t offer_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace isac::twin
