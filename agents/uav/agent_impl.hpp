// Agent::Impl, internal to agents/uav: one agent's DDS side. agent.cpp holds the participant,
// the scenarios and the serving of observations (the run tracker decides which run, the
// decision batch collects a step's observations, one backend call answers them);
// agent_status.cpp what it tells and is told about runs: its isac/agent_status, the twins'
// modes and episode events, isac/policy offers, and UAVs it cannot serve. Every member
// below the mutex is read and written under it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "agents/uav/agent.hpp"
#include "agents/uav/decision_batch.hpp"
#include "agents/uav/policy_offer_loader.hpp"
#include "agents/uav/run_tracker.hpp"
#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/wire.hpp"
#include "services/sim/config.hpp"

namespace isac::uav {

namespace fdds = eprosima::fastdds::dds;

// Episode progress of one served UAV.
struct UavTrack {
  bool started = false;
  uint32_t episode = 0;
  int64_t last_step = -1;
};

struct Agent::Impl {
  // Creates the participant and every endpoint; throws on bad options or if DDS refuses.
  explicit Impl(const AgentOptions& o);
  ~Impl();

  // Creates the participant and its endpoints, once for the agent's life (mu not held:
  // discovery callbacks take it).
  void open_participant();

  // ---- DDS callbacks ----

  void on_scenario(fdds::DataReader* reader);

  // Takes isac/policy offers: each is loaded (outside the lock: a checkpoint takes a while)
  // and played from its episode on; one whose scenario has not come yet waits for it.
  void on_policy(fdds::DataReader* reader);

  // Loads `offer` for its run's scenario, or keeps it until that scenario comes (mu not held).
  void take_offer(const isac::msg::PolicyOffer& offer);

  // The command line's policy, as logs and the status name it.
  std::string policy_name() const;

  // Plays the loaded offer from now on when step `at` is of its run and episode (mu held).
  void switch_to_offer_at(const dds::WireStep& at);

  // Takes per-UAV observations (isac/observation) or a --batched twin's observation batches
  // (every UAV's observations of a step) of the served run's twin.
  void on_observations(fdds::DataReader* reader) { take_observations<isac::msg::Observation>(reader); }
  void on_observation_batches(fdds::DataReader* reader) { take_observations<isac::msg::ObservationBatch>(reader); }

  template <class Sample>
  void take_observations(fdds::DataReader* reader);

  // Whether an observation of `run_id` belongs to a run other than the served one while the
  // served one is live (RunTracker): then it is counted and not served. An observation of the
  // served run marks the run as heard (mu held).
  bool of_a_foreign_run(uint64_t run_id);

  // Warns once per run about the given UAV ids that run `info`'s scenario (or --config) does
  // not have: the twin writes no observations for them (mu held).
  void note_unknown_ids(const isac::msg::ScenarioInfo& info);

  // Refuses run `run_id` (its policy cannot serve it): logs `reason` and publishes it once
  // per run (mu held).
  void refuse_run(uint64_t run_id, const std::string& reason);

  // Stops serving UAV `uav`: the twin keeps it for another agent (mu held).
  void drop_uav(uint64_t run_id, int uav);

  // Publishes that this agent serves the current run, once per run (mu held).
  void note_serving();

  // Writes this agent's status to isac/agent_status (mu held).
  void publish_status();

  // Takes isac/twin_mode samples into the run tracker: running, paused, stopping, or gone
  // (the instance of a twin whose participant left or was dropped after its lease).
  void on_twin_mode(fdds::DataReader* reader);

  void on_episode(fdds::DataReader* reader);

  // ---- serving (mu held) ----

  // Makes `run_id` the current run; false when its scenario is not known yet.
  bool enter_run(uint64_t run_id);

  // One served UAV's observation: a per-UAV sample, or entry `uav` of a batch.
  struct ObservationRef {
    dds::WireStep at;
    uint64_t seed = 0;
    int uav = 0;
    const isac::msg::Observation* sample = nullptr;
    const isac::msg::ObservationBatch* batch = nullptr;
  };

  void handle(const isac::msg::Observation& obs);

  // The served UAVs' entries of a batch, in increasing UAV order (mu held).
  void handle_batch(const isac::msg::ObservationBatch& batch);

  // Puts one observation into the open step's batch (answering it once complete); false when
  // the rest of a batch need not be tried (no participant, its run's scenario not known yet,
  // refused, or not fitting the scenario) (mu held).
  bool handle_one(const ObservationRef& ref);

  // UAVs whose observations make a step's batch complete: the served ids the scenario has (mu held).
  size_t expected_batch_size() const;

  // Decides for every UAV in the batch with one backend call (one forward of the learned
  // policy) and writes each one's message, then its action (mu held).
  void answer_batch();

  // Waits for stop(): the DDS callbacks do the serving.
  void run();

  AgentOptions options;
  std::set<int> served;
  std::unique_ptr<sim::Model> override_model, model;
  std::string model_text;
  const sim::Model* active = nullptr;
  std::unique_ptr<PolicyBackend> backend;
  uint64_t current_run = 0;
  // When the served run is over (finished, stopping, gone, or silent while not paused).
  RunTracker runs{kRunSilence};
  // Run ids of the isac/twin_mode instances seen (an instance that is no longer alive comes
  // without data).
  std::map<fdds::InstanceHandle_t, uint64_t> mode_instances;
  // Silence of the served run, while it is not paused, after which another run's observations
  // are served (a killed twin sends no RUN_FINISHED; DDS takes it for gone only after the
  // participant lease, 10 s); shorter than the join wait of a restarted twin (10 s).
  static constexpr std::chrono::seconds kRunSilence{3};
  std::map<uint64_t, isac::msg::ScenarioInfo> scenarios;
  // Run ids of `scenarios`, oldest first.
  std::deque<uint64_t> scenario_order;
  std::map<int, isac::msg::Observation> pending;
  // A --batched twin's batch that came before its scenario.
  std::optional<isac::msg::ObservationBatch> pending_batch;
  std::map<int, UavTrack> tracks;
  // The open step's batch; then the contiguous inputs and the decisions.
  DecisionBatch batch;
  isac::msg::AnswerBatch answer_batch_sample;
  std::vector<int> batch_ids;
  std::vector<float> batch_observations, batch_adapted;
  std::vector<UavDecision> decisions;
  isac::msg::Message message;
  isac::msg::Action action;

  mutable std::mutex mu;
  std::condition_variable cv;
  bool stop_requested = false;
  AgentCounters counters;

  dds::DdsHealth health;
  dds::CountingWriterListener action_listener, message_listener, status_listener;
  dds::CountingReaderListener scenario_listener, observation_listener, episode_listener, policy_listener;
  dds::CountingWriterListener answer_batch_listener;
  dds::CountingReaderListener observation_batch_listener, twin_mode_listener;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataWriter *message_writer = nullptr, *action_writer = nullptr, *status_writer = nullptr,
                   *answer_batch_writer = nullptr;
  // This agent in logs and isac/agent_status: "isac-agent[2] pid 4242".
  std::string agent_name;
  // GUID prefix of the current participant (as the twin names this agent's writers).
  std::string participant_prefix;
  // What the last status said: run, state, reason.
  uint64_t status_run = 0;
  isac::msg::AgentState status_state = isac::msg::AGENT_WAITING;
  std::string status_reason;
  // The policy the status names (the command line's until an offer is loaded), the offer's
  // SHA-256, run and first episode.
  std::string status_policy = policy_name(), status_policy_sha256;
  uint64_t status_policy_run = 0;
  uint32_t status_policy_from = 0;
  // An isac/policy offer whose scenario has not come yet; the loaded offer not yet played;
  // the offer being played (it owns the backend's model).
  std::optional<isac::msg::PolicyOffer> offer_waiting;
  std::unique_ptr<LoadedPolicyOffer> offered, playing;
  // UAVs of status_run's scenario (unknown: every id counts as in it).
  int status_num_uavs = std::numeric_limits<int>::max();
  // Runs in which some given UAV was not served; of them, those with unknown ids and the refused.
  std::set<uint64_t> unserved_runs, refused_runs;
  // UAVs dropped for another agent.
  std::vector<int> dropped;
};

}  // namespace isac::uav
