#include "services/twin/twin.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <stdexcept>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/wire.hpp"
#include "services/twin/answers.hpp"
#include "services/twin/validate.hpp"

namespace isac::twin {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using RC = eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Log the first few of a kind of event, then every 1000th, so a flood stays readable.
bool worth_logging(uint64_t count) { return count <= 20 || count % 1000 == 0; }

uint64_t random_run_id() {
  std::random_device rd;
  uint64_t id = 0;
  while (id == 0) id = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  return id;
}

// The agent (participant GUID prefix) of a sample.
AgentId agent_of(const fdds::SampleInfo& info) {
  AgentId id;
  const auto& prefix = info.sample_identity.writer_guid().guidPrefix;
  std::memcpy(id.data(), prefix.value, id.size());
  return id;
}

// The kind of an answer sample.
AnswerKind kind_of(const isac::msg::Action&) { return AnswerKind::kAction; }
AnswerKind kind_of(const isac::msg::Message&) { return AnswerKind::kMessage; }

// The UAV of an answer sample.
int uav_of(const isac::msg::Action& a) { return a.uav_id(); }
int uav_of(const isac::msg::Message& m) { return m.sender(); }

// What was taken from one answering writer: its lowest and highest sequence numbers and how
// many samples; the numbers between them that were never taken are superseded answers.
struct WriterSequences {
  int64_t lowest = 0, highest = 0;
  uint64_t taken = 0;
  // The superseded count this writer has contributed so far.
  uint64_t counted = 0;
};
// Per writer of one kind of answer.
using LastSequences = std::map<eprosima::fastrtps::rtps::GUID_t, WriterSequences>;

// The counters of one kind of answer (actions or messages), and its writers' last sequence numbers.
struct AnswerCounts {
  uint64_t &received, &accepted, &rejected, &stale, &superseded;
  LastSequences& last_sequence;
};

// The twin's shared-memory segment: room for four steps' samples (M observations and the
// state with its M(M-1) links; CDR sizes, rounded up), at least Fast DDS's 512 KiB. Samples are
// released once every reader has taken them; one that does not fit is dropped there and
// repaired only by the next heartbeat (100 ms).
uint32_t shm_segment_bytes(const sim::Model& model) {
  const uint64_t M = static_cast<uint64_t>(model.num_uavs);
  const uint64_t message_bytes = 24 + 4 * static_cast<uint64_t>(model.message_size);
  const uint64_t observation_bytes =
      64 + 4 * static_cast<uint64_t>(model.obs_size) + static_cast<uint64_t>(model.num_message_slots) * message_bytes;
  const uint64_t state_bytes = 512 + M * 72 + static_cast<uint64_t>(model.num_targets) * 64 +
                               static_cast<uint64_t>(model.num_bs) * 32 + M * (M - 1) * 24;
  const uint64_t bytes = 4 * (M * observation_bytes + state_bytes);
  return static_cast<uint32_t>(std::clamp<uint64_t>(bytes, 512 * 1024, uint64_t{1} << 30));
}

// "run 12 (label dds, seed 7)": a scenario's run, for log lines and errors.
std::string describe_run(const isac::msg::ScenarioInfo& info) {
  return "run " + std::to_string(info.run_id()) + " (label " + (info.label().empty() ? "?" : info.label()) + ", seed " +
         std::to_string(info.seed()) + ")";
}

}  // namespace

struct Twin::Impl {
  Impl(const sim::Model& m, const TwinOptions& o)
      : model(m),
        options(o),
        run_id(random_run_id()),
        state(sim::make_batch_state(model, 1)),
        actions(sim::make_batch_actions(model, 1)),
        answers(model.num_uavs, model.message_size),
        answered(model.num_uavs, 0),
        constructed_at(Clock::now()),
        scenario_listener(health, "isac/scenario writer"),
        state_listener(health, "isac/state writer"),
        observation_listener(health, "isac/observation writer"),
        episode_listener(health, "isac/episode writer"),
        scenario_reader_listener(health, "isac/scenario reader", [this](fdds::DataReader* r) { on_scenario(r); }),
        action_listener(health, "isac/action reader",
                        [this](fdds::DataReader* r) { on_answers<isac::msg::Action>(r, "action"); }),
        message_listener(health, "isac/message reader",
                         [this](fdds::DataReader* r) { on_answers<isac::msg::Message>(r, "message"); }),
        control_listener(health, "isac/control reader", [this](fdds::DataReader* r) { on_control(r); }),
        agent_status_listener(health, "isac/agent_status reader", [this](fdds::DataReader* r) { on_agent_status(r); }),
        answer_batch_listener(health, "isac/answer_batch reader",
                              [this](fdds::DataReader* r) { on_answer_batches(r); }),
        policy_listener(health, "isac/policy writer") {
    dds::ParticipantOptions po;
    po.domain = options.domain;
    po.name = options.name;
    po.statistics = options.statistics;
    po.fresh_participant_id = true;  // a restarted twin gets a new shared-memory port
    po.shm_segment_bytes = shm_segment_bytes(model);
    participant = std::make_unique<dds::Participant>(po);
    // First the scenario reader: the durable scenario of a twin already on the domain arrives
    // during run()'s discovery window.
    scenario_reader = participant->reader(dds::Channel::kScenario, &scenario_reader_listener);
    scenario_writer = participant->writer(dds::Channel::kScenario, &scenario_listener);
    state_writer = participant->writer(dds::Channel::kState, &state_listener);
    if (options.batched_samples) {
      observation_batch_writer = participant->writer(dds::Channel::kObservationBatch, &observation_listener);
      answer_batch_reader = participant->reader(dds::Channel::kAnswerBatch, &answer_batch_listener);
    } else {
      for (int m = 0; m < model.num_uavs; ++m) {
        observation_writers.push_back(
            participant->writer(dds::Channel::kObservation, &observation_listener, {dds::uav_partition(m)}));
      }
    }
    episode_writer = participant->writer(dds::Channel::kEpisode, &episode_listener);
    action_reader = participant->reader(dds::Channel::kAction, &action_listener);
    message_reader = participant->reader(dds::Channel::kMessage, &message_listener);
    control_reader = participant->reader(dds::Channel::kControl, &control_listener);
    participant->reader(dds::Channel::kAgentStatus, &agent_status_listener);
    policy_writer = participant->writer(dds::Channel::kPolicy, &policy_listener);
    observations.resize(model.num_uavs);
    frame.run_id(run_id);
    frame.links().reserve(static_cast<size_t>(model.num_uavs) * (model.num_uavs - 1));
  }

  ~Impl() {
    // Listeners must not run while members go away: delete the entities first.
    participant.reset();
  }

  // ---- DDS callbacks (Fast DDS threads) ----

  // The verdict on an action or message for the open step (mu held).
  Check check(const isac::msg::Action& a) const { return check_action(model, a, key, open); }
  Check check(const isac::msg::Message& m) const { return check_message(model, m, key, open); }
  // The counters of the kind of answer a sample is (mu held).
  AnswerCounts counts_for(const isac::msg::Action&) {
    return {counters.received_actions(), counters.accepted_actions(),   counters.rejected_actions(),
            counters.stale_actions(),    counters.superseded_actions(), action_sequences};
  }
  AnswerCounts counts_for(const isac::msg::Message&) {
    return {counters.received_messages(), counters.accepted_messages(),   counters.rejected_messages(),
            counters.stale_messages(),    counters.superseded_messages(), message_sequences};
  }

  // Counts the samples `info`'s writer wrote within the range of sequence numbers taken from it
  // that were never taken (KEEP_LAST history replaced them). Samples of different instances
  // (UAVs) can be taken out of sequence order, so the count is the range minus what was taken:
  // a late sample moves one answer from superseded back to received (mu held).
  static void count_superseded(const fdds::SampleInfo& info, AnswerCounts& n) {
    const int64_t sequence = info.sample_identity.sequence_number().to64long();
    auto [it, first] = n.last_sequence.try_emplace(info.sample_identity.writer_guid());
    WriterSequences& w = it->second;
    if (first) {
      w.lowest = w.highest = sequence;
    } else {
      w.lowest = std::min(w.lowest, sequence);
      w.highest = std::max(w.highest, sequence);
    }
    ++w.taken;
    const uint64_t span = static_cast<uint64_t>(w.highest - w.lowest + 1);
    const uint64_t missing = span > w.taken ? span - w.taken : 0;
    n.superseded = n.superseded - w.counted + missing;
    w.counted = missing;
  }

  // Takes the actions or messages (`kind`) of `reader` into the answer table, counting each verdict.
  template <class Sample>
  void on_answers(fdds::DataReader* reader, const std::string& kind) {
    // One sample object per Fast DDS thread and kind, reused: no construction per callback.
    thread_local Sample sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == RC::RETCODE_OK) {
      std::lock_guard<std::mutex> lock(mu);
      AnswerCounts n = counts_for(sample);
      // Disposals and unregistrations take sequence numbers too: no gap, not an answer.
      count_superseded(info, n);
      if (!info.valid_data) continue;
      take_answer(sample, agent_of(info), kind);
    }
  }

  // Takes one action or message (`kind`) of `agent` into the answer table, counting its
  // verdict (mu held).
  template <class Sample>
  void take_answer(const Sample& sample, const AgentId& agent, const std::string& kind) {
    AnswerCounts n = counts_for(sample);
    ++n.received;
    const Check c = check(sample);
    if (c.verdict == Verdict::kRejected) {
      if (worth_logging(++n.rejected)) {
        dds::log_line("rejected " + kind + ": " + c.reason + " (" + std::to_string(n.rejected) + " rejected so far)");
      }
      return;
    }
    Recorded r = Recorded::kDuplicate;
    if (c.verdict != Verdict::kStale) {
      const Claim claim = answers.claim(uav_of(sample), agent, kind_of(sample));
      if (claim.dropped) drop_agent(uav_of(sample), claim.first, *claim.dropped);
      if (claim.accept) r = answers.record(sample, claim.replace);
    }
    if (r == Recorded::kDuplicate) {
      ++n.stale;
      if (dds::log_verbose()) {
        dds::log_line("stale " + kind + ": " +
                      (c.reason.empty() ? std::string("duplicate for the open step") : c.reason));
      }
      return;
    }
    ++n.accepted;
    if (r == Recorded::kCompletedAll) {
      all_answered_at = Clock::now();
      cv.notify_all();
    }
  }

  // Takes agents' answer batches (--batched): each entry is the message, then the action, of
  // one UAV, taken as the per-UAV samples would be. A malformed batch is one rejected action;
  // batches a writer wrote that were never taken count as superseded actions.
  void on_answer_batches(fdds::DataReader* reader) {
    thread_local isac::msg::AnswerBatch batch;
    thread_local isac::msg::Action action;
    thread_local isac::msg::Message message;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&batch, &info) == RC::RETCODE_OK) {
      std::lock_guard<std::mutex> lock(mu);
      AnswerCounts n{counters.received_actions(), counters.accepted_actions(),   counters.rejected_actions(),
                     counters.stale_actions(),    counters.superseded_actions(), batch_sequences};
      count_superseded(info, n);
      if (!info.valid_data) continue;
      const std::string misfit = dds::answer_batch_misfit(model, batch);
      if (!misfit.empty()) {
        ++n.received;
        if (worth_logging(++n.rejected)) {
          dds::log_line("rejected answer batch: " + misfit + " (" + std::to_string(n.rejected) + " rejected so far)");
        }
        continue;
      }
      const AgentId agent = agent_of(info);
      for (size_t i = 0; i < batch.uav_ids().size(); ++i) {
        dds::answer_of(model, batch, i, action, message);
        take_answer(message, agent, "message");
        take_answer(action, agent, "action");
      }
    }
  }

  // Takes scenarios: before this run is published, another run's one is what run() refuses
  // to share the domain with; afterwards each new foreign run is counted and logged.
  void on_scenario(fdds::DataReader* reader) {
    isac::msg::ScenarioInfo info;
    fdds::SampleInfo si;
    while (reader->take_next_sample(&info, &si) == RC::RETCODE_OK) {
      if (!si.valid_data || info.run_id() == run_id) continue;
      std::lock_guard<std::mutex> lock(mu);
      if (!foreign_runs.insert(info.run_id()).second) continue;
      if (!published) {
        if (!foreign_at_start) foreign_at_start = info;
        cv.notify_all();
        continue;
      }
      note_foreign_twin(info);
    }
  }

  // Counts and logs another twin's run seen while this one runs (mu held).
  void note_foreign_twin(const isac::msg::ScenarioInfo& info) {
    ++counters.foreign_twins();
    dds::log_line("another twin's " + describe_run(info) + " appeared on domain " + std::to_string(options.domain) +
                  ": its agents' answers are counted stale; run " + std::to_string(run_id) + " goes on (" +
                  std::to_string(counters.foreign_twins()) + " foreign twin(s) so far)");
  }

  // Waits until options.discovery_ms after construction for another run's scenario on the
  // domain; throws naming it when one came, else marks this run as published. With
  // discovery_ms 0 it does not check: a run seen so far is counted as appeared while running.
  void refuse_a_shared_domain() {
    std::unique_lock<std::mutex> lock(mu);
    if (options.discovery_ms <= 0) {
      published = true;
      if (foreign_at_start) note_foreign_twin(*foreign_at_start);
      return;
    }
    cv.wait_until(lock, constructed_at + std::chrono::milliseconds(options.discovery_ms),
                  [&] { return foreign_at_start.has_value() || stop_requested; });
    if (foreign_at_start) {
      throw std::runtime_error("domain " + std::to_string(options.domain) + " already has another twin's " +
                               describe_run(*foreign_at_start) +
                               ": two twins on one domain corrupt both runs; start this one with another --domain");
    }
    published = true;
  }

  // The name of an agent for log lines: its status's "isac-agent[2] pid 4242 (prefix)", or
  // its GUID prefix when no status came (mu held).
  std::string agent_name(const AgentId& agent) const {
    const std::string prefix = dds::guid_prefix_text(agent);
    auto it = agent_names.find(prefix);
    return it == agent_names.end() ? "agent " + prefix : it->second + " (" + prefix + ")";
  }

  // Agent `second` answers UAV `uav`, which agent `first` serves: logs it, counts it and tells
  // `second` (an isac/episode SECOND_WRITER event) to stop serving it (mu held).
  void drop_agent(int uav, const AgentId& first, const AgentId& second) {
    ++counters.second_writers();
    dds::log_line("UAV " + std::to_string(uav) + " is answered by two agents: " + agent_name(first) + " and " +
                  agent_name(second) + "; keeping " + agent_name(first));
    // An agent's status may come after its first answers: name it when it does.
    for (const AgentId& agent : {first, second}) {
      const std::string prefix = dds::guid_prefix_text(agent);
      if (!agent_names.count(prefix)) unnamed_second_writer_agents[prefix] = uav;
    }
    isac::msg::EpisodeEvent e;
    e.run_id(run_id);
    e.kind(isac::msg::SECOND_WRITER);
    e.episode(key.episode);
    e.seed(run_seed);
    e.uav_id(uav);
    e.writer(dds::guid_prefix_text(second));
    episode_writer->write(&e);
  }

  // Takes agent status samples: remembers each agent's name, and logs (once per agent, run,
  // state and reason) what an agent of this run does not serve; counts agents refusing it.
  void on_agent_status(fdds::DataReader* reader) {
    isac::msg::AgentStatus s;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&s, &info) == RC::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu);
      agent_names[s.participant()] = s.agent();
      confirmations.note(s);
      if (policy) cv.notify_all();
      if (auto unnamed = unnamed_second_writer_agents.find(s.participant());
          unnamed != unnamed_second_writer_agents.end()) {
        dds::log_line("agent " + s.participant() + " (of the two agents of UAV " + std::to_string(unnamed->second) +
                      ") is " + s.agent() + " (" + s.participant() + ")");
        unnamed_second_writer_agents.erase(unnamed);
        cv.notify_all();
      }
      if (s.run_id() != run_id || s.reason().empty()) continue;
      const std::string what = std::string(dds::agent_state_name(s.state())) + ": " + s.reason();
      if (!agent_reports.insert(s.agent() + '\n' + what).second) continue;
      if (s.state() == isac::msg::AGENT_REFUSED && refusing.insert(s.agent()).second) ++counters.refusing_agents();
      dds::log_line("agent " + s.agent() + " " +
                    (s.state() == isac::msg::AGENT_REFUSED ? "refuses this run: " : "does not serve every UAV: ") +
                    s.reason());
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
    isac::msg::ScenarioInfo info = dds::scenario_info(
        model, run_id, options.seed, static_cast<uint32_t>(options.deadline_ms), options.realtime, options.label);
    info.batched_samples(options.batched_samples);
    scenario_writer->write(&info);
  }

  // Offers `checkpoint` to this run's agents from episode `from_episode` on (mu held).
  void publish_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint, uint32_t from_episode) {
    policy = std::move(checkpoint);
    policy_from_episode = from_episode;
    policy_confirmed = false;
    isac::msg::PolicyOffer offer = make_policy_offer(*policy, run_id, from_episode);
    policy_writer->write(&offer);
    dds::log_line("offering policy " + policy->name + " (sha256 " + policy->sha256.substr(0, 12) + ", " +
                  std::to_string(policy->bytes.size()) + " bytes) from episode " + std::to_string(from_episode));
  }

  // Before episode `episode`: when it plays an offered checkpoint not yet confirmed, waits
  // (options.policy_wait_ms at most) until the agents confirm it for every UAV.
  void wait_for_policy(uint32_t episode) {
    std::unique_lock<std::mutex> lock(mu);
    if (!policy || policy_confirmed || episode < policy_from_episode) return;
    const std::string sha = policy->sha256;
    const auto ready = [&] { return stop_requested || confirmations.confirmed(run_id, sha, episode, model.num_uavs); };
    if (!cv.wait_for(lock, std::chrono::milliseconds(options.policy_wait_ms), ready)) {
      dds::log_line("warning: episode " + std::to_string(episode) + " starts without every agent on policy " +
                    policy->name + ": " + confirmations.unconfirmed(run_id, sha, episode, model.num_uavs));
    } else if (!stop_requested) {
      dds::log_line("every agent plays policy " + policy->name + " from episode " + std::to_string(episode));
    }
    policy_confirmed = true;
  }

  void publish_episode_event(isac::msg::EpisodeEventKind kind, uint32_t episode, const sim::EpisodeResult* r,
                             uint32_t missed) {
    isac::msg::EpisodeEvent e;
    e.run_id(run_id);
    e.kind(kind);
    e.episode(episode);
    e.seed(run_seed);
    e.world_seed(sim::episode_world_seed(run_seed, episode));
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
    if (options.batched_samples) {
      dds::fill_observation_batch(model, state, {run_id, episode, step}, run_seed, observation_batch);
      observation_batch_writer->write(&observation_batch);
      return;
    }
    for (int m = 0; m < model.num_uavs; ++m) {
      dds::fill_observation(model, state, m, {run_id, episode, step}, run_seed, observations[m]);
      observation_writers[m]->write(&observations[m]);
    }
  }

  void publish_state(uint32_t episode, const isac::msg::TwinCounters& totals, int missed, int missing,
                     double latency_ms) {
    frame.episode(episode);
    dds::fill_state(model, state, actions, answered, frame);
    auto& fm = frame.metrics();
    fm.missed_actions(missed);
    fm.missing_messages(missing);
    fm.step_latency_ms(latency_ms);
    frame.counters(totals);
    state_writer->write(&frame);
    std::shared_ptr<const isac::msg::ScenarioState> copy;
    if (options.keep_state || options.on_state) copy = std::make_shared<const isac::msg::ScenarioState>(frame);
    {
      std::lock_guard<std::mutex> lock(mu);
      published_step = static_cast<uint32_t>(state.step[0]);
      if (options.keep_state) latest_state = copy;
    }
    if (options.on_state) options.on_state(copy);
  }

  isac::msg::TwinCounters snapshot_counters() const {
    isac::msg::TwinCounters c = counters;
    c.incompatible_qos(health.incompatible_qos.load());
    c.samples_lost(health.samples_lost.load());
    c.samples_rejected(health.samples_rejected.load());
    return c;
  }

  // ---- the lockstep ----

  // What opening a step found.
  enum class Opened { kOpen, kStopped, kReset };

  // Waits (mu held via `lock`) while paused without steps to take; a step taken while
  // paused uses one of them.
  Opened wait_while_paused(std::unique_lock<std::mutex>& lock) {
    cv.wait(lock, [&] { return stop_requested || reset_requested || !paused || paused_steps > 0; });
    if (stop_requested) return Opened::kStopped;
    if (reset_requested) return Opened::kReset;
    if (paused) --paused_steps;
    return Opened::kOpen;
  }

  // Waits (mu held via `lock`) until every UAV answered, the deadline or stop; every
  // options.resend_ms writes the observations of the UAVs without an action again.
  void wait_for_answers(std::unique_lock<std::mutex>& lock, Clock::time_point deadline) {
    const int M = model.num_uavs;
    auto done = [&] { return stop_requested || answers.all_complete(); };
    if (options.resend_ms <= 0) {
      cv.wait_until(lock, deadline, done);
      return;
    }
    const auto every = std::chrono::milliseconds(options.resend_ms);
    while (!cv.wait_until(lock, std::min(deadline, Clock::now() + every), done) && Clock::now() < deadline) {
      std::vector<int> silent;
      for (int m = 0; m < M; ++m) {
        if (!answers.has_action(m)) silent.push_back(m);
      }
      counters.resent_observations() += silent.size();
      lock.unlock();
      if (options.batched_samples) {
        if (!silent.empty()) observation_batch_writer->write(&observation_batch);
      } else {
        for (int m : silent) observation_writers[m]->write(&observations[m]);
      }
      lock.lock();
    }
  }

  // Opens step `step` of `episode` for answers once not paused (or a step command came);
  // kStopped / kReset when a stop or reset came first.
  Opened open_step(uint32_t episode, uint32_t step) {
    std::unique_lock<std::mutex> lock(mu);
    const Opened opened = wait_while_paused(lock);
    if (opened != Opened::kOpen) return opened;
    key = {run_id, episode, step};
    open = true;
    answers.clear();
    return Opened::kOpen;
  }

  // When the open step stops waiting for answers: deadline_ms after `published_at`
  // (join_timeout_ms for the run's first step), in real time no later than the next tick,
  // which it advances by one step_s.
  Clock::time_point step_deadline(Clock::time_point published_at, bool first_of_run, Clock::time_point& next_tick) {
    Clock::time_point deadline = published_at + std::chrono::milliseconds(options.deadline_ms);
    if (first_of_run && options.join_timeout_ms > 0) {
      deadline = published_at + std::chrono::milliseconds(options.join_timeout_ms);
    }
    if (options.realtime) {
      next_tick = std::max(next_tick, published_at) +
                  std::chrono::microseconds(static_cast<int64_t>(model.config.episode.step_s * 1e6));
      if (!first_of_run) deadline = std::min(deadline, next_tick);
    }
    return deadline;
  }

  // Waits for the answers up to `deadline`, closes the step and turns the answers into the
  // world's actions; `latency_ms` is published -> last answer in, -1 when the deadline came
  // first. False when stopped before every UAV answered.
  bool close_step(Clock::time_point published_at, Clock::time_point deadline, AnswerGaps& gaps, double& latency_ms) {
    std::unique_lock<std::mutex> lock(mu);
    wait_for_answers(lock, deadline);
    open = false;
    if (stop_requested && !answers.all_complete()) return false;
    latency_ms = -1;
    if (answers.all_complete()) {
      latency_ms = std::chrono::duration<double, std::milli>(all_answered_at - published_at).count();
      timings.step_latency_ms.add(latency_ms);
    }
    gaps = answers.apply(actions, answered);
    counters.missed_actions() += gaps.missed_actions;
    counters.missing_messages() += gaps.missing_messages;
    ++counters.steps();
    return true;
  }

  // One step: observations out, answers in (or deadline), world stepped, state out. Returns
  // kStopped / kReset when stopped or reset before the step could be taken.
  Opened run_step(uint32_t episode, bool first_of_run, Clock::time_point& next_tick, int& missed_out) {
    const uint32_t step = static_cast<uint32_t>(state.step[0]);
    const Opened opened = open_step(episode, step);
    if (opened != Opened::kOpen) return opened;
    const Clock::time_point published_at = Clock::now();
    publish_observations(episode, step);
    const double publish_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - published_at).count();
    const Clock::time_point deadline = step_deadline(published_at, first_of_run, next_tick);
    AnswerGaps gaps;
    double latency_ms = -1;
    if (!close_step(published_at, deadline, gaps, latency_ms)) return Opened::kStopped;
    const int missed = gaps.missed_actions, missing = gaps.missing_messages;
    if (missed > 0 && (dds::log_verbose() || worth_logging(counters.missed_actions()))) {
      dds::log_line("episode " + std::to_string(episode) + " step " + std::to_string(step) + ": " +
                    std::to_string(missed) + " UAV(s) missed the deadline and hovered silent");
    }
    const Clock::time_point step_started = Clock::now();
    sim::step_env(model, state, actions, 0);
    const double step_took_ms = std::chrono::duration<double, std::milli>(Clock::now() - step_started).count();
    {
      std::lock_guard<std::mutex> lock(mu);
      timings.publish_ms.add(publish_took_ms);
      timings.world_step_ms.add(step_took_ms);
    }
    missed_out = missed;
    publish_state(episode, snapshot_counters(), missed, missing, latency_ms);
    if (options.realtime) {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_until(lock, next_tick, [&] { return stop_requested; });
    }
    return Opened::kOpen;
  }

  std::vector<sim::EpisodeResult> run() {
    std::vector<sim::EpisodeResult> results;
    refuse_a_shared_domain();
    publish_scenario();
    if (options.policy) {
      std::lock_guard<std::mutex> lock(mu);
      publish_policy(options.policy, 0);
    }
    dds::log_line("run " + std::to_string(run_id) + " on domain " + std::to_string(options.domain) + ": " +
                  std::to_string(model.num_uavs) + " UAVs, " + std::to_string(model.config.episode.max_steps) +
                  " steps per episode, deadline " + std::to_string(options.deadline_ms) + " ms" +
                  (options.realtime ? ", real time" : ", as fast as agents answer"));
    bool first = true;
    Clock::time_point next_tick = Clock::now();
    for (long e = 0; options.episodes == 0 || e < options.episodes; ++e) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (stop_requested || end_requested) break;
      }
      const uint32_t episode = static_cast<uint32_t>(e);
      {
        std::lock_guard<std::mutex> lock(mu);
        current_episode = episode;
      }
      wait_for_policy(episode);
      sim::reset_env(model, state, 0, sim::episode_world_seed(run_seed, episode));
      std::fill(actions.move.begin(), actions.move.end(), sim::kHoverMove);
      std::fill(actions.power.begin(), actions.power.end(), sim::kSilentPower);
      std::fill(answered.begin(), answered.end(), 0);
      publish_episode_event(isac::msg::EPISODE_STARTED, episode, nullptr, 0);
      publish_state(episode, snapshot_counters(), 0, 0, -1);
      sim::EpisodeAccumulator acc(model.config.reward.discount);
      uint32_t missed_in_episode = 0;
      bool stopped = false, reset = false;
      while (!state.done[0]) {
        int missed = 0;
        const Opened stepped = run_step(episode, first, next_tick, missed);
        if (stepped == Opened::kReset) {
          reset = true;
          break;
        }
        if (stepped == Opened::kStopped) {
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
      if (reset) {
        std::lock_guard<std::mutex> lock(mu);
        reset_requested = false;
        run_seed = reset_seed.value_or(run_seed);
        dds::log_line("episode " + std::to_string(episode) +
                      " reset by command (not counted); the next plays run seed " + std::to_string(run_seed));
        continue;
      }
      const sim::EpisodeResult r = acc.result();
      results.push_back(r);
      {
        std::lock_guard<std::mutex> lock(mu);
        ++counters.episodes();
      }
      publish_episode_event(isac::msg::EPISODE_FINISHED, episode, &r, missed_in_episode);
      if (options.on_episode) {
        options.on_episode(
            {run_id, episode, run_seed, sim::episode_world_seed(run_seed, episode), r, missed_in_episode});
      }
      dds::log_line("episode " + std::to_string(episode) + ": coverage " + std::to_string(r.coverage) +
                    ", instant coverage " + std::to_string(r.instant_coverage_mean) + ", discounted reward " +
                    std::to_string(r.discounted_reward) + ", missed " + std::to_string(missed_in_episode) +
                    " UAV-steps");
    }
    publish_episode_event(isac::msg::RUN_FINISHED, static_cast<uint32_t>(results.size()), nullptr, 0);
    episode_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 500000000u));
    {
      std::unique_lock<std::mutex> lock(mu);
      // A second agent found in a short run may not have sent its status yet: give it a moment
      // to be named in the log (bounded; nothing of the run waits on it).
      cv.wait_for(lock, std::chrono::seconds(3),
                  [&] { return unnamed_second_writer_agents.empty() || stop_requested; });
      finished = true;
    }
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
  bool open = false, paused = options.start_paused, stop_requested = false;
  // Steps still to take while paused (step commands), a reset asked for and its seed.
  uint64_t paused_steps = 0;
  bool reset_requested = false;
  std::optional<uint64_t> reset_seed;
  // Whether run() returns when the current episode ends (end_after_episode()).
  bool end_requested = false;
  // The run seed episodes are played with (options.seed until a reset names another).
  uint64_t run_seed = options.seed;
  // Whether run() returned; the step of the last published state.
  bool finished = false;
  uint32_t published_step = 0;
  // The episode being played (snapshot()).
  uint32_t current_episode = 0;
  // The last published state (options.keep_state).
  std::shared_ptr<const isac::msg::ScenarioState> latest_state;
  // Answers to the open step, and whether each UAV's action came in the last step taken.
  AnswerTable answers;
  std::vector<uint8_t> answered;
  Clock::time_point all_answered_at;
  isac::msg::TwinCounters counters;
  TwinTimings timings;
  // Per answering writer, the last sequence number taken (see count_superseded).
  LastSequences action_sequences, message_sequences, batch_sequences;
  // When the participant was made (the discovery window counts from here).
  const Clock::time_point constructed_at;
  // Whether this run's scenario is out (before: the discovery window of run()).
  bool published = false;
  // Other runs seen on isac/scenario; the first one seen before this run was published.
  std::set<uint64_t> foreign_runs;
  std::optional<isac::msg::ScenarioInfo> foreign_at_start;

  std::vector<isac::msg::Observation> observations;
  isac::msg::ScenarioState frame;

  dds::DdsHealth health;
  dds::CountingWriterListener scenario_listener, state_listener, observation_listener, episode_listener;
  dds::CountingReaderListener scenario_reader_listener, action_listener, message_listener, control_listener,
      agent_status_listener, answer_batch_listener;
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
  dds::CountingWriterListener policy_listener;
  fdds::DataWriter* policy_writer = nullptr;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataWriter *scenario_writer = nullptr, *state_writer = nullptr, *episode_writer = nullptr;
  // One writer per UAV, each in the UAV's partition; with batched_samples instead one writer
  // of every UAV's observations and the reader of the agents' answer batches.
  std::vector<fdds::DataWriter*> observation_writers;
  fdds::DataWriter* observation_batch_writer = nullptr;
  fdds::DataReader* answer_batch_reader = nullptr;
  isac::msg::ObservationBatch observation_batch;
  fdds::DataReader *scenario_reader = nullptr, *action_reader = nullptr, *message_reader = nullptr,
                   *control_reader = nullptr;
};

Twin::Twin(const sim::Model& model, const TwinOptions& options) {
  if (options.deadline_ms < 1) {
    throw std::invalid_argument("deadline_ms = " + std::to_string(options.deadline_ms) +
                                ": expected at least 1 (ms to wait for a step's answers)");
  }
  impl_ = std::make_unique<Impl>(model, options);
}

Twin::~Twin() = default;

std::vector<sim::EpisodeResult> Twin::run() { return impl_->run(); }

void Twin::stop() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->stop_requested = true;
  impl_->cv.notify_all();
}

isac::msg::TwinCounters Twin::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->snapshot_counters();
}

TwinTimings Twin::timings() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->timings;
}

uint64_t Twin::run_id() const { return impl_->run_id; }

void Twin::end_after_episode() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->end_requested = true;
}

std::string Twin::command(const TwinCommand& c) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl& i = *impl_;
  if (i.stop_requested || i.finished) return "the twin is stopping";
  switch (c.kind) {
    case TwinCommand::Kind::kStart:
    case TwinCommand::Kind::kResume:
      i.paused = false;
      i.paused_steps = 0;
      dds::log_line(std::string(c.kind == TwinCommand::Kind::kStart ? "started" : "resumed") + " by command");
      break;
    case TwinCommand::Kind::kPause:
      i.paused = true;
      i.paused_steps = 0;
      dds::log_line("paused by command");
      break;
    case TwinCommand::Kind::kStop:
      i.stop_requested = true;
      dds::log_line("stop requested by command");
      break;
    case TwinCommand::Kind::kStep:
      if (!i.paused) return "step needs a paused twin (mode is running): pause first";
      i.paused_steps += c.steps;
      break;
    case TwinCommand::Kind::kReset:
      i.reset_requested = true;
      i.reset_seed = c.seed;
      i.paused_steps = 0;
      break;
  }
  i.cv.notify_all();
  return "";
}

TwinSnapshot Twin::snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  const Impl& i = *impl_;
  TwinSnapshot s;
  s.run_id = i.run_id;
  s.seed = i.run_seed;
  s.paused = i.paused;
  s.stopping = i.stop_requested;
  s.finished = i.finished;
  s.episode = i.current_episode;
  s.step = i.published_step;
  for (size_t m = 0; m < i.answered.size(); ++m) {
    if (i.answered[m]) s.matched_uavs.push_back(static_cast<int>(m));
  }
  s.state = i.latest_state;
  s.policy = i.policy;
  s.policy_from_episode = i.policy_from_episode;
  s.policy_confirmed = i.policy_confirmed;
  return s;
}

uint32_t Twin::offer_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint) {
  if (!checkpoint) throw std::invalid_argument("offer_policy: no checkpoint");
  std::lock_guard<std::mutex> lock(impl_->mu);
  Impl& i = *impl_;
  const uint32_t from = i.current_episode + 1;
  i.publish_policy(std::move(checkpoint), from);
  i.cv.notify_all();
  return from;
}

}  // namespace isac::twin
