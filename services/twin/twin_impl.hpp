// Twin::Impl, internal to services/twin: the DDS side of one twin run around its Lockstep.
// twin.cpp holds the loop (publish, wait, step, publish) and the public API; twin_peers.cpp
// the callbacks about the other participants (answers in, agents' status, control commands,
// other twins' scenarios and claims) and the run's announcements (scenario, mode, policy).
// Every member below the mutex is read and written under it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/twin/domain_lock.hpp"
#include "services/twin/lockstep.hpp"
#include "services/twin/transport.hpp"
#include "services/twin/twin.hpp"

namespace isac::twin {

using Clock = LockstepClock;

// Log the first few of a kind of event, then every 1000th, so a flood stays readable.
inline bool worth_logging(uint64_t count) { return count <= 20 || count % 1000 == 0; }

// "run 12 (label dds, seed 7)": a scenario's run, for log lines and errors.
std::string describe_run(const isac::msg::ScenarioInfo& info);

struct Twin::Impl : AnswerSink {
  Impl(const sim::Model& m, const TwinOptions& o);
  ~Impl() override;

  // ---- the loop (twin.cpp) ----
  // What a step or its wait ended with.
  enum class Opened { kOpen, kStopped, kReset };
  std::vector<sim::EpisodeResult> run();
  // Plays episode `episode` (false when the loop is to stop: stopped during it, or ended).
  bool play_episode(uint32_t episode, bool& first, std::vector<sim::EpisodeResult>& results);
  Opened run_step(uint32_t episode, bool first_of_run, int& missed_out);
  // Waits (mu held via `lock`) until the open step is due, writing the observations of the
  // UAVs without an action again every options.resend_ms.
  void wait_for_answers(std::unique_lock<std::mutex>& lock, Clock::time_point deadline);
  void wait_for_policy(uint32_t episode);
  void publish_episode_event(isac::msg::EpisodeEventKind kind, uint32_t episode, const sim::EpisodeResult* r,
                             uint32_t missed);
  void publish_state(uint32_t episode, const isac::msg::TwinCounters& totals, int missed, int missing,
                     double latency_ms);
  isac::msg::TwinCounters snapshot_counters() const;

  // ---- answers and peers (twin_peers.cpp; Fast DDS threads) ----
  void take_answer(const isac::msg::Action& action, const AgentId& agent) override;
  void take_answer(const isac::msg::Message& message, const AgentId& agent) override;
  void reject_batch(const std::string& why) override;
  void add_superseded(AnswerKind kind, int64_t delta) override;
  template <class Sample>
  void take(const Sample& sample, const AgentId& agent, const char* kind);
  void on_scenario(eprosima::fastdds::dds::DataReader* reader);
  void on_twin_mode(eprosima::fastdds::dds::DataReader* reader);
  void on_agent_status(eprosima::fastdds::dds::DataReader* reader);
  void on_control(eprosima::fastdds::dds::DataReader* reader);
  void note_foreign_twin(const isac::msg::ScenarioInfo& info);
  void refuse_a_shared_domain();
  void drop_agent(int uav, const AgentId& first, const AgentId& second);
  std::string agent_name(const AgentId& agent) const;
  void publish_scenario();
  void announce_mode();
  void publish_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint, uint32_t from_episode);

  const sim::Model model;
  const TwinOptions options;
  const uint64_t run_id;
  sim::BatchState state;
  sim::BatchActions actions;
  // Whether each UAV's action came in the last step taken.
  std::vector<uint8_t> answered;
  // When the participant was made (the discovery window counts from here).
  const Clock::time_point constructed_at;

  mutable std::mutex mu;
  std::condition_variable cv;
  // The rules of the lockstep and the lockstep counters.
  Lockstep lockstep;
  // Whether run() returned.
  bool finished = false;
  // The last published state (options.keep_state).
  std::shared_ptr<const isac::msg::ScenarioState> latest_state;
  // Time to write the M observations and to step the world model (ms).
  DurationHistogram publish_ms, world_step_ms;
  // Whether this run's scenario is out (before: the discovery window of run()).
  bool published = false;
  // Other runs seen on isac/scenario; the first one seen before this run was published, and
  // every one seen then (to name a claim's run).
  std::set<uint64_t> foreign_runs;
  std::optional<isac::msg::ScenarioInfo> foreign_at_start;
  std::map<uint64_t, isac::msg::ScenarioInfo> foreign_scenarios;
  // Other live twins' runs that claim the domain (isac/twin_mode not stopping), and the run of
  // each isac/twin_mode instance seen (a gone instance comes without data).
  std::set<uint64_t> foreign_claims;
  std::map<eprosima::fastdds::dds::InstanceHandle_t, uint64_t> claim_instances;
  // Whether run() is ending (the mode says stopping), and the mode last announced.
  bool ending = false, mode_announced = false;
  isac::msg::TwinModeKind announced_mode = isac::msg::TWIN_RUNNING;
  // Agent names by participant GUID prefix (from isac/agent_status).
  std::map<std::string, std::string> agent_names;
  // Agents of a second-writer report whose status had not come yet, by prefix: their UAV.
  std::map<std::string, int> unnamed_second_writer_agents;
  // What agents reported for this run ("agent\nstate: reason"), each logged once.
  std::set<std::string> agent_reports;
  // Agents that refused this run.
  std::set<std::string> refusing;
  // The checkpoint offered on isac/policy (null: none), the episode it plays from, whether
  // the agents confirmed it, and every agent's last status (who confirmed).
  std::shared_ptr<const PolicyCheckpoint> policy = options.policy;
  uint32_t policy_from_episode = 0;
  bool policy_confirmed = false;
  PolicyConfirmations confirmations;

  isac::msg::ScenarioState frame;
  // The host-wide claim of the domain (options.lock_dir).
  std::unique_ptr<DomainLock> domain_lock;
  dds::DdsHealth health;
  dds::CountingWriterListener scenario_listener, state_listener, episode_listener, policy_listener, mode_listener;
  dds::CountingReaderListener scenario_reader_listener, control_listener, agent_status_listener, mode_reader_listener;
  std::unique_ptr<dds::Participant> participant;
  eprosima::fastdds::dds::DataWriter *scenario_writer = nullptr, *state_writer = nullptr, *episode_writer = nullptr,
                                     *policy_writer = nullptr, *mode_writer = nullptr;
  // The step data path (per-UAV or batched samples).
  std::unique_ptr<Transport> transport;
};

}  // namespace isac::twin
