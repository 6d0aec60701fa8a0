#include "agents/uav/agent.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "agents/uav/policy_offer_loader.hpp"
#include "agents/uav/uav_ids.hpp"
#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/wire.hpp"
#include "services/sim/config.hpp"

namespace isac::uav {

namespace fdds = eprosima::fastdds::dds;
using RC = eprosima::fastrtps::types::ReturnCode_t;

namespace {

// One served UAV's observation in the open step's batch.
struct BatchSlot {
  bool present = false;
  std::vector<float> observation, adapted;
};

// Episode progress of one served UAV.
struct UavTrack {
  bool started = false;
  uint32_t episode = 0;
  int64_t last_step = -1;
};

}  // namespace

struct Agent::Impl {
  explicit Impl(const AgentOptions& o)
      : options(o),
        served(o.uav_ids.begin(), o.uav_ids.end()),
        action_listener(health, "isac/action writer"),
        message_listener(health, "isac/message writer"),
        status_listener(health, "isac/agent_status writer"),
        scenario_listener(health, "isac/scenario reader", [this](fdds::DataReader* r) { on_scenario(r); }),
        observation_listener(health, "isac/observation reader", [this](fdds::DataReader* r) { on_observations(r); }),
        episode_listener(health, "isac/episode reader", [this](fdds::DataReader* r) { on_episode(r); }),
        policy_listener(health, "isac/policy reader", [this](fdds::DataReader* r) { on_policy(r); }),
        answer_batch_listener(health, "isac/answer_batch writer"),
        observation_batch_listener(health, "isac/observation_batch reader",
                                   [this](fdds::DataReader* r) { on_observation_batches(r); }) {
    if (options.uav_ids.empty()) throw std::invalid_argument("uav_ids = (none): expected at least one UAV id");
    validate_backend_spec(options.backend);
    if (!options.config_path.empty()) {
      override_model = std::make_unique<sim::Model>(sim::make_model(sim::load_config(options.config_path)));
      // Fail now, not at the first observation, on a bad policy name.
      make_policy_backend(options.backend, *override_model);
    }
    open_participant();
  }

  ~Impl() { participant.reset(); }

  // Creates the participant and its endpoints (mu not held: discovery callbacks take it).
  void open_participant() {
    dds::ParticipantOptions po;
    po.domain = options.domain;
    po.fresh_participant_id = true;  // a restarted or reopened agent gets a new shared-memory port
    po.name = "isac-agent[" + compact_id_list(options.uav_ids) + "]";
    agent_name = po.name + " pid " + std::to_string(::getpid());
    po.statistics = options.statistics;
    auto p = std::make_unique<dds::Participant>(po);
    fdds::DataWriter* mw = p->writer(dds::Channel::kMessage, &message_listener);
    fdds::DataWriter* aw = p->writer(dds::Channel::kAction, &action_listener);
    fdds::DataWriter* sw = p->writer(dds::Channel::kAgentStatus, &status_listener);
    // The batched topics of a --batched twin; DDS Security permissions made before they
    // existed refuse them, and then this agent serves per-UAV samples only.
    fdds::DataWriter* bw = nullptr;
    std::string batched_refused;
    try {
      bw = p->writer(dds::Channel::kAnswerBatch, &answer_batch_listener);
    } catch (const std::exception& e) {
      batched_refused = e.what();
    }
    {
      // The writers first: a callback of the readers below may answer at once.
      std::lock_guard<std::mutex> lock(mu);
      message_writer = mw;
      action_writer = aw;
      status_writer = sw;
      answer_batch_writer = bw;
      answer_batch_sample.agent_key(std::random_device{}() * 0x100000000ull + std::random_device{}());
      participant_prefix = dds::guid_prefix_text(*p->get());
      reopening = false;
      publish_status();
    }
    p->reader(dds::Channel::kEpisode, &episode_listener);
    p->reader(dds::Channel::kScenario, &scenario_listener);
    p->reader(dds::Channel::kPolicy, &policy_listener);
    // Only the served UAVs' observation writers match this reader (one partition per UAV).
    std::vector<std::string> partitions;
    for (int id : options.uav_ids) partitions.push_back(dds::uav_partition(id));
    fdds::DataReader* obs_reader = p->reader(dds::Channel::kObservation, &observation_listener, partitions);
    // A twin with --batched writes every UAV's observations as one sample per step instead.
    fdds::DataReader* batch_reader = nullptr;
    if (bw) {
      try {
        batch_reader = p->reader(dds::Channel::kObservationBatch, &observation_batch_listener);
      } catch (const std::exception& e) {
        batched_refused = e.what();
      }
    }
    if (!batched_refused.empty()) {
      dds::log_line("warning: " + batched_refused + "; a --batched twin cannot be served, per-UAV twins can");
    }
    std::lock_guard<std::mutex> lock(mu);
    participant = std::move(p);
    observation_reader = obs_reader;
    observation_batch_reader = batch_reader;
    last_observation = std::chrono::steady_clock::now();
  }

  // Opens a fresh participant, then deletes the old one. Fast DDS 2.9's shared-memory
  // transport keeps, per participant, the port segments it has sent to; when a killed twin is
  // restarted under the same participant id, the new twin recreates its port segment and the
  // old mapping swallows every sample sent to it (measured: an agent that outlived a SIGKILLed
  // twin answered every observation of the next twin, and none arrived). A new participant
  // maps the ports afresh, under a fresh random participant id (ParticipantOptions::
  // fresh_participant_id), so with a port the new twin has not mapped yet; it is opened while
  // the old one still holds its id, so the two never share one. The twin's observations are TRANSIENT_LOCAL,
  // so the step that triggered this is delivered again to the new reader.
  void reopen_participant() {
    std::unique_ptr<dds::Participant> old;
    {
      std::lock_guard<std::mutex> lock(mu);
      message_writer = action_writer = status_writer = answer_batch_writer = nullptr;
      observation_reader = observation_batch_reader = nullptr;
      pending.clear();
      pending_batch.reset();
      drop_batch();
      old = std::move(participant);
    }
    open_participant();
    old.reset();
  }

  // ---- DDS callbacks ----

  void on_scenario(fdds::DataReader* reader) {
    isac::msg::ScenarioInfo info;
    fdds::SampleInfo si;
    while (reader->take_next_sample(&info, &si) == RC::RETCODE_OK) {
      if (!si.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      if (!scenarios.count(info.run_id())) scenario_order.push_back(info.run_id());
      scenarios[info.run_id()] = info;
      // Keep the newest few (run ids are random: the map's order is not their age).
      while (scenario_order.size() > 8) {
        scenarios.erase(scenario_order.front());
        scenario_order.pop_front();
      }
      if (dds::log_verbose()) dds::log_line("scenario of run " + std::to_string(info.run_id()) + " received");
      note_unknown_ids(info);
      // Observations that came before their scenario.
      auto waiting = std::move(pending);
      pending.clear();
      for (auto& [uav, obs] : waiting) handle(obs);
      if (auto batch = std::move(pending_batch)) {
        pending_batch.reset();
        handle_batch(*batch);
      }
    }
    // An offer that came before its run's scenario.
    std::optional<isac::msg::PolicyOffer> offer;
    {
      std::lock_guard<std::mutex> lock(mu);
      if (offer_waiting && (override_model || scenarios.count(offer_waiting->run_id()))) {
        offer = std::move(offer_waiting);
        offer_waiting.reset();
      }
    }
    if (offer) take_offer(*offer);
  }

  // Takes isac/policy offers: each is loaded (outside the lock: a checkpoint takes a while)
  // and played from its episode on; one whose scenario has not come yet waits for it.
  void on_policy(fdds::DataReader* reader) {
    isac::msg::PolicyOffer offer;
    fdds::SampleInfo si;
    while (reader->take_next_sample(&offer, &si) == RC::RETCODE_OK) {
      if (si.valid_data) take_offer(offer);
    }
  }

  // Loads `offer` for its run's scenario, or keeps it until that scenario comes (mu not held).
  void take_offer(const isac::msg::PolicyOffer& offer) {
    std::unique_ptr<sim::Model> scenario;
    {
      std::lock_guard<std::mutex> lock(mu);
      if (override_model) {
        scenario = std::make_unique<sim::Model>(*override_model);
      } else if (auto it = scenarios.find(offer.run_id()); it != scenarios.end()) {
        scenario = std::make_unique<sim::Model>(dds::model_of(it->second));
      } else {
        offer_waiting = offer;
        return;
      }
    }
    std::unique_ptr<LoadedPolicyOffer> loaded;
    std::string error;
    try {
      loaded = load_policy_offer(offer, *scenario, options.backend.actions);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(mu);
    if (!loaded) {
      dds::log_line("run " + std::to_string(offer.run_id()) + ": " + error + "; keeping " +
                    (backend ? backend->name() : policy_name()));
      status_reason = error;
      publish_status();
      return;
    }
    dds::log_line("run " + std::to_string(offer.run_id()) + ": loaded policy " + loaded->name + " (sha256 " +
                  loaded->sha256.substr(0, 12) + "), playing it from episode " + std::to_string(loaded->from_episode));
    status_policy = loaded->name;
    status_policy_sha256 = loaded->sha256;
    status_policy_run = loaded->run_id;
    status_policy_from = loaded->from_episode;
    offered = std::move(loaded);
    publish_status();
  }

  // The command line's policy, as logs and the status name it.
  std::string policy_name() const {
    return options.backend.checkpoint.empty() ? options.backend.policy : options.backend.checkpoint;
  }

  // Plays the loaded offer from now on when step `at` is of its run and episode (mu held).
  void switch_to_offer_at(const dds::WireStep& at) {
    if (!offered || offered->run_id != at.run_id || at.episode < offered->from_episode) return;
    answer_batch();  // with the policy its observations were reset for
    playing = std::move(offered);
    backend = std::move(playing->backend);
    active = playing->model.get();
    tracks.clear();
    dds::log_line("run " + std::to_string(at.run_id) + ": playing policy " + playing->name + " from episode " +
                  std::to_string(at.episode));
  }

  // Takes per-UAV observations (isac/observation) or a --batched twin's observation batches
  // (every UAV's observations of a step) of the served run's twin.
  void on_observations(fdds::DataReader* reader) { take_observations<isac::msg::Observation>(reader); }
  void on_observation_batches(fdds::DataReader* reader) { take_observations<isac::msg::ObservationBatch>(reader); }

  template <class Sample>
  void take_observations(fdds::DataReader* reader) {
    // One sample object per Fast DDS thread and type, reused: its lists keep their storage.
    thread_local Sample sample;
    fdds::SampleInfo si;
    while (reader->take_next_sample(&sample, &si) == RC::RETCODE_OK) {
      if (!si.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      last_observation = std::chrono::steady_clock::now();
      if (reopening || of_a_foreign_run(sample.run_id()) ||
          !from_known_twin(si.sample_identity.writer_guid().guidPrefix)) {
        continue;
      }
      if constexpr (std::is_same_v<Sample, isac::msg::Observation>) {
        handle(sample);
      } else {
        handle_batch(sample);
      }
    }
  }

  // Whether `obs` belongs to a run other than the served one while the served one is live
  // (neither finished nor silent for kRunSilence): then it is counted and not served, and its
  // twin is not taken as known (so switching to it later reopens the participant as for a
  // restarted twin). An observation of the served run marks the run as heard (mu held).
  bool of_a_foreign_run(uint64_t run_id) {
    const auto now = std::chrono::steady_clock::now();
    if (current_run == 0) return false;
    if (run_id == current_run) {
      current_run_heard = now;
      return false;
    }
    if (current_run_finished || now - current_run_heard >= kRunSilence) return false;
    if (++counters.foreign_observations <= 20 || counters.foreign_observations % 1000 == 0) {
      dds::log_line("observation of run " + std::to_string(run_id) + " (another twin?) ignored while serving run " +
                    std::to_string(current_run) + " (" + std::to_string(counters.foreign_observations) + " so far)");
    }
    return true;
  }

  // Warns once per run about the given UAV ids that run `info`'s scenario (or --config) does
  // not have: the twin writes no observations for them (mu held).
  void note_unknown_ids(const isac::msg::ScenarioInfo& info) {
    const int num_uavs = override_model ? override_model->num_uavs : info.num_uavs();
    std::vector<int> unknown;
    for (int id : options.uav_ids) {
      if (id >= num_uavs) unknown.push_back(id);
    }
    if (unknown.empty() || !unserved_runs.insert(info.run_id()).second) return;
    ++counters.unserved_runs;
    const std::string reason = "UAV id(s) " + id_list(unknown) + " not in the " + std::to_string(num_uavs) +
                               "-UAV scenario (ids 0.." + std::to_string(num_uavs - 1) + ")";
    dds::log_line("warning: run " + std::to_string(info.run_id()) + ": " + reason + "; not served");
    status_run = info.run_id();
    status_num_uavs = num_uavs;
    status_reason = reason;
    if (unknown.size() == options.uav_ids.size()) status_state = isac::msg::AGENT_REFUSED;
    publish_status();
  }

  // Refuses run `run_id` (its policy cannot serve it): logs `reason` and publishes it once
  // per run (mu held).
  void refuse_run(uint64_t run_id, const std::string& reason) {
    if (!refused_runs.insert(run_id).second) return;
    if (unserved_runs.insert(run_id).second) ++counters.unserved_runs;
    dds::log_line("cannot serve run " + std::to_string(run_id) + ": " + reason);
    status_run = run_id;
    status_state = isac::msg::AGENT_REFUSED;
    status_reason = reason;
    publish_status();
  }

  // Stops serving UAV `uav`: the twin keeps it for another agent (mu held).
  void drop_uav(uint64_t run_id, int uav) {
    if (!served.erase(uav)) return;
    if (unserved_runs.insert(run_id).second) ++counters.unserved_runs;
    const std::string reason = "UAV " + std::to_string(uav) + " is served by another agent (the twin keeps it)";
    dds::log_line("run " + std::to_string(run_id) + ": " + reason + "; no longer serving it");
    status_run = run_id;
    status_reason = status_reason.empty() ? reason : status_reason + "; " + reason;
    dropped.push_back(uav);
    publish_status();
    if (auto it = batch_slots.find(uav); it != batch_slots.end() && it->second.present) {
      it->second.present = false;
      --batch_count;
    }
    if (batch_count > 0 && batch_count >= expected_batch_size()) answer_batch();
  }

  // Publishes that this agent serves the current run, once per run (mu held).
  void note_serving() {
    if (status_run == current_run && status_state == isac::msg::AGENT_SERVING) return;
    if (status_run != current_run) status_reason.clear();
    status_run = current_run;
    status_num_uavs = active->num_uavs;
    status_state = isac::msg::AGENT_SERVING;
    publish_status();
  }

  // Writes this agent's status to isac/agent_status (mu held).
  void publish_status() {
    if (!status_writer) return;
    isac::msg::AgentStatus s;
    s.agent(agent_name);
    s.pid(static_cast<uint32_t>(::getpid()));
    s.participant(participant_prefix);
    s.run_id(status_run);
    s.state(status_state);
    for (int id : options.uav_ids) {
      const bool serving = served.count(id) && id < status_num_uavs && status_state != isac::msg::AGENT_REFUSED;
      (serving ? s.uav_ids() : s.unserved_uav_ids()).push_back(id);
    }
    s.reason(status_reason);
    s.policy(status_policy);
    s.policy_sha256(status_policy_sha256);
    s.policy_run_id(status_policy_run);
    s.policy_from_episode(status_policy_from);
    status_writer->write(&s);
  }

  // Whether observations from the twin participant `prefix` can be answered on this
  // participant; the first time a twin appears after another one was served, asks run() to
  // reopen the participant (reopen_participant) and answers false (mu held).
  bool from_known_twin(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
    if (known_twins.count(prefix)) return true;
    const bool first = known_twins.empty();
    known_twins.insert(prefix);
    if (first) return true;
    ++counters.reopened;
    reopening = true;
    dds::log_line("a new twin appeared: reopening the DDS participant");
    cv.notify_all();
    return false;
  }

  void on_episode(fdds::DataReader* reader) {
    isac::msg::EpisodeEvent e;
    fdds::SampleInfo si;
    while (reader->take_next_sample(&e, &si) == RC::RETCODE_OK) {
      if (!si.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      if (e.kind() == isac::msg::SECOND_WRITER && e.writer() == participant_prefix) drop_uav(e.run_id(), e.uav_id());
      if (e.kind() == isac::msg::RUN_FINISHED && current_run == 0 && unserved_runs.count(e.run_id())) {
        // A run this agent could serve none of (unknown ids, refused) has ended.
        dds::log_line("run " + std::to_string(e.run_id()) + " finished; this agent served none of its UAVs");
        if (options.once) {
          stop_requested = true;
          cv.notify_all();
        }
      }
      if (e.kind() == isac::msg::RUN_FINISHED && e.run_id() == current_run && current_run != 0) {
        current_run_finished = true;
        dds::log_line("run " + std::to_string(e.run_id()) + " finished after " + std::to_string(e.episode()) +
                      " episode(s)");
        if (options.once) {
          stop_requested = true;
          cv.notify_all();
        }
      }
    }
  }

  // ---- serving (mu held) ----

  // Makes `run_id` the current run; false when its scenario is not known yet.
  bool enter_run(uint64_t run_id) {
    if (run_id == current_run && backend) return true;
    const sim::Model* m = override_model.get();
    if (!m) {
      auto it = scenarios.find(run_id);
      if (it == scenarios.end()) return false;
      if (!model || it->second.config_json() != model_text) {
        backend.reset();
        model = std::make_unique<sim::Model>(dds::model_of(it->second));
        model_text = it->second.config_json();
      }
      m = model.get();
    }
    backend.reset();
    backend = make_policy_backend(options.backend, *m);
    active = m;
    // An offer of an earlier run is not played in this one: the command line's policy is,
    // until this run's twin offers another.
    if (playing && playing->run_id != run_id) playing.reset();
    if (offered && offered->run_id != run_id) offered.reset();
    if (!offered) {
      status_policy = policy_name();
      status_policy_sha256.clear();
      status_policy_run = run_id;
      status_policy_from = 0;
    }
    current_run = run_id;
    current_run_finished = false;
    current_run_heard = std::chrono::steady_clock::now();
    tracks.clear();
    ++counters.runs;
    std::string outside;
    for (int id : options.uav_ids) {
      if (id < m->num_uavs) continue;
      outside += ' ';
      outside += std::to_string(id);
    }
    dds::log_line("serving run " + std::to_string(run_id) + " with " + backend->name() + " for UAV(s) " +
                  filter_expression(options.uav_ids) +
                  (outside.empty() ? "" : "; not in this " + std::to_string(m->num_uavs) + "-UAV scenario:" + outside));
    return true;
  }

  // One served UAV's observation: a per-UAV sample, or entry `uav` of a batch.
  struct ObservationRef {
    dds::WireStep at;
    uint64_t seed = 0;
    int uav = 0;
    const isac::msg::Observation* sample = nullptr;
    const isac::msg::ObservationBatch* batch = nullptr;
  };

  void handle(const isac::msg::Observation& obs) {
    handle_one({{obs.run_id(), obs.episode(), obs.step()}, obs.seed(), obs.uav_id(), &obs, nullptr});
  }

  // The served UAVs' entries of a batch, in increasing UAV order (mu held).
  void handle_batch(const isac::msg::ObservationBatch& batch) {
    const dds::WireStep at = dds::step_of(batch);
    for (int uav : served) {
      if (uav >= batch.num_uavs()) break;
      if (!handle_one({at, batch.seed(), uav, nullptr, &batch})) break;
    }
  }

  // Puts one observation into the open step's batch (answering it once complete); false when
  // the rest of a batch need not be tried (no participant, its run's scenario not known yet,
  // refused, or not fitting the scenario) (mu held).
  bool handle_one(const ObservationRef& ref) {
    if (reopening || !action_writer) {
      // Served again once the fresh participant receives it.
      return false;
    }
    const int uav = ref.uav;
    if (!served.count(uav)) {
      ++counters.rejected_observations;
      return true;
    }
    // One answer per step for all served UAVs: a batch that a later step (or run) overtakes
    // is answered as it is; an observation of a step the batch has passed is not.
    const dds::WireStep& at = ref.at;
    if (before_batch(at)) {
      ++counters.stale_observations;
      return true;
    }
    if (after_batch(at)) answer_batch();
    bool entered = false;
    try {
      entered = enter_run(at.run_id);
    } catch (const std::exception& e) {
      refuse_run(at.run_id, e.what());
      ++counters.rejected_observations;
      return false;
    }
    if (!entered) {
      if (ref.sample) {
        pending[uav] = *ref.sample;
      } else {
        pending_batch = *ref.batch;
      }
      return false;
    }
    note_serving();
    switch_to_offer_at(at);
    const sim::Model& m = *active;
    const std::string misfit =
        ref.sample ? dds::observation_misfit(m, *ref.sample) : dds::observation_batch_misfit(m, *ref.batch);
    if (!misfit.empty()) {
      if (++counters.rejected_observations <= 20) {
        dds::log_line((ref.sample ? "UAV " + std::to_string(uav) + ": observation" : std::string("observation batch")) +
                      " does not fit the " + std::to_string(m.num_uavs) + "-UAV scenario, ignored: " + misfit);
      }
      return ref.sample != nullptr;
    }
    UavTrack& t = tracks[uav];
    if (!t.started || t.episode != at.episode) {
      backend->reset({uav}, at.episode, ref.seed);
      t.started = true;
      t.episode = at.episode;
      t.last_step = -1;
      ++counters.resets;
    } else if (static_cast<int64_t>(at.step) <= t.last_step) {
      ++counters.stale_observations;
      return true;
    }
    BatchSlot& slot = batch_slots[uav];
    if (slot.present) {
      // A copy of an observation already in the batch (the twin re-sent it).
      ++counters.stale_observations;
      return true;
    }
    slot.present = true;
    if (ref.sample) {
      slot.observation.assign(ref.sample->values().begin(), ref.sample->values().end());
      dds::read_adapted(m, *ref.sample, slot.adapted);
    } else {
      const float* values = ref.batch->values().data() + static_cast<size_t>(uav) * m.obs_size;
      slot.observation.assign(values, values + m.obs_size);
      const size_t adapted_floats = static_cast<size_t>(m.num_message_slots) * m.adapted_size;
      const float* adapted = ref.batch->adapted().data() + static_cast<size_t>(uav) * adapted_floats;
      slot.adapted.assign(adapted, adapted + adapted_floats);
    }
    batch_at = at;
    batch_answers_batched = ref.batch != nullptr;
    ++batch_count;
    if (batch_count >= expected_batch_size()) answer_batch();
    return true;
  }

  // UAVs whose observations make a step's batch complete: the served ids the scenario has (mu held).
  size_t expected_batch_size() const {
    if (!active) return served.size();
    return static_cast<size_t>(
        std::count_if(served.begin(), served.end(), [&](int id) { return id < active->num_uavs; }));
  }

  // Whether `at` is a later step than the open batch's (or of another run): then the batch
  // will not complete and is answered as it is (mu held).
  bool after_batch(const dds::WireStep& at) const {
    if (batch_count == 0) return false;
    if (at.run_id != batch_at.run_id) return true;
    return at.episode != batch_at.episode ? at.episode > batch_at.episode : at.step > batch_at.step;
  }

  // Whether `at` is an earlier step of the open batch's run (an observation the twin has
  // moved past while the batch waits): it is not answered (mu held).
  bool before_batch(const dds::WireStep& at) const {
    if (batch_count == 0 || at.run_id != batch_at.run_id) return false;
    return at.episode != batch_at.episode ? at.episode < batch_at.episode : at.step < batch_at.step;
  }

  // Decides for every UAV in the batch with one backend call (one forward of the learned
  // policy) and writes each one's message, then its action (mu held).
  void answer_batch() {
    if (batch_count == 0) return;
    batch_ids.clear();
    batch_observations.clear();
    batch_adapted.clear();
    for (auto& [uav, slot] : batch_slots) {
      if (!slot.present) continue;
      batch_ids.push_back(uav);
      batch_observations.insert(batch_observations.end(), slot.observation.begin(), slot.observation.end());
      batch_adapted.insert(batch_adapted.end(), slot.adapted.begin(), slot.adapted.end());
      slot.present = false;
    }
    batch_count = 0;
    const auto decide_started = std::chrono::steady_clock::now();
    backend->act_batch(batch_ids, batch_observations, batch_adapted, decisions);
    counters.decide_ns += static_cast<uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - decide_started)
            .count());
    if (batch_answers_batched) {
      // One sample for all of them (the observations came in a batch: a --batched twin).
      isac::msg::AnswerBatch& out = answer_batch_sample;
      out.run_id(batch_at.run_id);
      out.episode(batch_at.episode);
      out.step(batch_at.step);
      out.uav_ids().clear();
      out.moves().clear();
      out.power_indices().clear();
      out.messages().clear();
      for (size_t i = 0; i < batch_ids.size(); ++i) {
        tracks[batch_ids[i]].last_step = batch_at.step;
        dds::add_answer(batch_ids[i], decisions[i].move, decisions[i].power, decisions[i].message, out);
      }
      answer_batch_writer->write(&out);
      counters.answered += batch_ids.size();
      ++counters.batches;
      return;
    }
    for (size_t i = 0; i < batch_ids.size(); ++i) {
      const int uav = batch_ids[i];
      tracks[uav].last_step = batch_at.step;
      // The message first: the twin waits for it when the action transmits.
      dds::fill_message(uav, batch_at, decisions[i].message, message);
      message_writer->write(&message);
      dds::fill_action(uav, batch_at, decisions[i].move, decisions[i].power, action);
      action_writer->write(&action);
      ++counters.answered;
    }
    ++counters.batches;
  }

  // Forgets the open batch without answering it (the participant is reopened: the twin's
  // durable observations come again) (mu held).
  void drop_batch() {
    for (auto& [uav, slot] : batch_slots) slot.present = false;
    batch_count = 0;
  }

  // Whether a twin's observation writer is matched but nothing arrived for kSilentReopen
  // (mu held). A twin SIGKILLed while writing into this participant's shared-memory port can
  // leave the port unusable (measured in the restart test: the next twin matched, its
  // observations never came); a killed twin is unmatched after the 3 s lease, so a matched,
  // silent writer for longer than that means a live twin this participant cannot hear.
  bool deaf() const {
    if (!observation_reader || current_run == 0) return false;
    if (std::chrono::steady_clock::now() - last_observation < kSilentReopen) return false;
    for (fdds::DataReader* reader : {observation_reader, observation_batch_reader}) {
      fdds::SubscriptionMatchedStatus status;
      if (reader && reader->get_subscription_matched_status(status) == RC::RETCODE_OK && status.current_count > 0) {
        return true;
      }
    }
    return false;
  }

  void run() {
    std::unique_lock<std::mutex> lock(mu);
    while (true) {
      cv.wait_for(lock, std::chrono::seconds(1), [&] { return stop_requested || reopening; });
      if (stop_requested) {
        // The last status reaches the matched twins before the participant goes (bounded):
        // a twin that found this agent answering another's UAV names it from that status.
        fdds::DataWriter* last_status = status_writer;
        lock.unlock();
        if (last_status) last_status->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));
        return;
      }
      if (!reopening && deaf()) {
        ++counters.reopened_silent;
        reopening = true;
        dds::log_line("a twin is matched but no observation came for 5 s: reopening the DDS participant");
      }
      if (!reopening) continue;
      lock.unlock();
      reopen_participant();
      lock.lock();
    }
  }

  AgentOptions options;
  std::set<int> served;
  std::unique_ptr<sim::Model> override_model, model;
  std::string model_text;
  const sim::Model* active = nullptr;
  std::unique_ptr<PolicyBackend> backend;
  uint64_t current_run = 0;
  // Whether the served run has finished (RUN_FINISHED), and when its last observation came.
  bool current_run_finished = false;
  std::chrono::steady_clock::time_point current_run_heard = std::chrono::steady_clock::now();
  // Silence of the served run after which another run's observations are served (a killed
  // twin sends no RUN_FINISHED): the participant lease (3 s), after which DDS too takes a
  // silent twin for gone; shorter than the join wait of a restarted twin (5-10 s).
  static constexpr std::chrono::seconds kRunSilence{3};
  std::map<uint64_t, isac::msg::ScenarioInfo> scenarios;
  // Run ids of `scenarios`, oldest first.
  std::deque<uint64_t> scenario_order;
  std::map<int, isac::msg::Observation> pending;
  // A --batched twin's batch that came before its scenario.
  std::optional<isac::msg::ObservationBatch> pending_batch;
  std::map<int, UavTrack> tracks;
  // The open step's batch: per served UAV its observation and adapted messages (storage
  // reused), how many are in, and the step; then the contiguous inputs and the decisions.
  std::map<int, BatchSlot> batch_slots;
  size_t batch_count = 0;
  dds::WireStep batch_at;
  // Whether the open batch's observations came in an observation batch (answered with one
  // isac/answer_batch sample) rather than per UAV.
  bool batch_answers_batched = false;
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
  dds::CountingReaderListener observation_batch_listener;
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
  // Twin participants whose observations arrived on this agent (over its whole life).
  std::set<eprosima::fastrtps::rtps::GuidPrefix_t> known_twins;
  // run() is to reopen the participant; observations are ignored until it has.
  bool reopening = false;
  // The observation reader of the current participant, and when an observation last came.
  fdds::DataReader *observation_reader = nullptr, *observation_batch_reader = nullptr;
  std::chrono::steady_clock::time_point last_observation = std::chrono::steady_clock::now();
  // Silence of a matched twin after which the participant is reopened (see deaf()).
  static constexpr std::chrono::seconds kSilentReopen{5};
};

Agent::Agent(const AgentOptions& options) : impl_(std::make_unique<Impl>(options)) {}

Agent::~Agent() = default;

void Agent::run() { impl_->run(); }

void Agent::stop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->stop_requested = true;
  impl_->cv.notify_all();
}

AgentCounters Agent::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  AgentCounters c = impl_->counters;
  c.dds_faults = impl_->health.incompatible_qos + impl_->health.samples_lost + impl_->health.samples_rejected;
  return c;
}

}  // namespace isac::uav
