// Agent: one or more UAVs served over DDS. It finds the twin with no configuration (DDS
// discovery on the loopback default), learns the scenario from isac/scenario (or --config),
// takes the observations of its UAVs only (a content-filtered reader on isac/observation),
// and, once every served UAV's observation of a step is in, decides for all of them with one
// backend call (one forward of the learned policy) and answers each with a message
// (isac/message) and an action (isac/action). It resets a
// UAV's controller when the observation's run or episode changes, seeding it with
// sim::agent_seed(seed, episode, uav), so a DDS episode equals the in-process one; a twin
// that restarts is a new run and is served the same way. It serves one run at a time: an
// observation of another run (a second twin on the domain) is counted and ignored until the
// served run is over (RunTracker: finished, stopping, gone, or silent for 3 s while not paused). It publishes its state
// on isac/agent_status and says, once per run, what it cannot serve: UAV ids the scenario does not have, a policy that
// does not fit the scenario (refused), a UAV the twin keeps for another agent (an isac/episode SECOND_WRITER event
// naming this agent: it stops serving it).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "agents/uav/policy_backend.hpp"
#include "agents/uav/uav_ids.hpp"
#include "services/dds/settings.hpp"

namespace isac::uav {

// How an Agent runs.
struct AgentOptions {
  // DDS domain id.
  int domain = 0;
  // UAVs served (distinct, >= 0).
  std::vector<int> uav_ids;
  // The policy.
  BackendSpec backend;
  // Scenario file to use instead of the twin's isac/scenario (empty: the twin's).
  std::string config_path;
  // Fast DDS statistics DataWriters on.
  bool statistics = false;
  // Return from run() once the first served run has finished (RUN_FINISHED).
  bool once = false;
  // Fast DDS's shared-memory transport beside UDP (dds::ParticipantOptions::shared_memory).
  bool shared_memory = false;
  // The deployment's DDS settings (transports, heartbeat, discovery servers, security), which
  // the program's main fills (services/cli/dds_environment); the defaults stay on loopback.
  dds::DdsSettings dds{};
};

// What an agent has done so far.
struct AgentCounters {
  // Steps answered, all UAVs together.
  uint64_t answered = 0;
  // Backend calls that answered them: one per step with all served UAVs' observations in
  // (more when a step's batch was overtaken before it was complete).
  uint64_t batches = 0;
  // Time spent in those backend calls (the policy's decisions), ns.
  uint64_t decide_ns = 0;
  // Episode starts (UAV resets), all UAVs together.
  uint64_t resets = 0;
  // Twin runs joined.
  uint64_t runs = 0;
  // Observations dropped: malformed (wrong sizes) or for a UAV not served.
  uint64_t rejected_observations = 0;
  // Duplicate or out-of-order observations ignored.
  uint64_t stale_observations = 0;
  // DDS faults (incompatible QoS, lost and rejected samples).
  uint64_t dds_faults = 0;
  // Observations of another run ignored while the served run was live (another twin).
  uint64_t foreign_observations = 0;
  // Runs in which a given UAV was not served (not in the scenario, refused, or kept by the
  // twin for another agent).
  uint64_t unserved_runs = 0;
};

class Agent {
 public:
  // Creates the participant and endpoints; throws on bad options or if DDS refuses.
  explicit Agent(const AgentOptions& options);
  ~Agent();
  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  // Serves until stop() (or, with `once`, until the first run it served has finished), with
  // the one DDS participant made by the constructor: a restarted twin, a new run or a pause
  // of any length needs no new one (UDP on loopback keeps no state of a dead peer).
  void run();
  // Makes run() return; callable from any thread.
  void stop();
  // The totals so far.
  AgentCounters counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace isac::uav
