#include "agents/uav/agent.hpp"

#include <unistd.h>

#include <algorithm>
#include <random>
#include <stdexcept>
#include <type_traits>

#include "agents/uav/agent_impl.hpp"
#include "agents/uav/uav_ids.hpp"

namespace isac::uav {

using RC = eprosima::fastrtps::types::ReturnCode_t;

Agent::Impl::Impl(const AgentOptions& o)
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
                                 [this](fdds::DataReader* r) { on_observation_batches(r); }),
      twin_mode_listener(health, "isac/twin_mode reader", [this](fdds::DataReader* r) { on_twin_mode(r); }) {
  if (options.uav_ids.empty()) throw std::invalid_argument("uav_ids = (none): expected at least one UAV id");
  validate_backend_spec(options.backend);
  if (!options.config_path.empty()) {
    override_model = std::make_unique<sim::Model>(sim::make_model(sim::load_config(options.config_path)));
    // Fail now, not at the first observation, on a bad policy name.
    make_policy_backend(options.backend, *override_model);
  }
  open_participant();
}

Agent::Impl::~Impl() { participant.reset(); }

void Agent::Impl::open_participant() {
  dds::ParticipantOptions po;
  po.domain = options.domain;
  po.shared_memory = options.shared_memory;
  po.name = "isac-agent[" + compact_id_list(options.uav_ids) + "]";
  agent_name = po.name + " pid " + std::to_string(::getpid());
  po.statistics = options.statistics;
  po.settings = options.dds;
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
    publish_status();
  }
  p->reader(dds::Channel::kEpisode, &episode_listener);
  p->reader(dds::Channel::kScenario, &scenario_listener);
  p->reader(dds::Channel::kPolicy, &policy_listener);
  // The twins' modes: a paused run is waited for, a stopping or gone one is left. DDS
  // Security permissions made before the topic existed refuse it; then a run is left after
  // kRunSilence without observations, as for a twin that announces no mode.
  try {
    p->reader(dds::Channel::kTwinMode, &twin_mode_listener);
  } catch (const std::exception& e) {
    dds::log_line("warning: " + std::string(e.what()) + "; a paused twin's run is left after " +
                  std::to_string(kRunSilence.count()) + " s without observations");
  }
  // Only the served UAVs' observation writers match this reader (one partition per UAV).
  std::vector<std::string> partitions;
  for (int id : options.uav_ids) partitions.push_back(dds::uav_partition(id));
  p->reader(dds::Channel::kObservation, &observation_listener, partitions);
  // A twin with --batched writes every UAV's observations as one sample per step instead.
  if (bw) {
    try {
      p->reader(dds::Channel::kObservationBatch, &observation_batch_listener);
    } catch (const std::exception& e) {
      batched_refused = e.what();
    }
  }
  if (!batched_refused.empty()) {
    dds::log_line("warning: " + batched_refused + "; a --batched twin cannot be served, per-UAV twins can");
  }
  std::lock_guard<std::mutex> lock(mu);
  participant = std::move(p);
}

void Agent::Impl::on_scenario(fdds::DataReader* reader) {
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

std::string Agent::Impl::policy_name() const {
  return options.backend.checkpoint.empty() ? options.backend.policy : options.backend.checkpoint;
}

template <class Sample>
void Agent::Impl::take_observations(fdds::DataReader* reader) {
  // One sample object per Fast DDS thread and type, reused: its lists keep their storage.
  thread_local Sample sample;
  fdds::SampleInfo si;
  while (reader->take_next_sample(&sample, &si) == RC::RETCODE_OK) {
    if (!si.valid_data) continue;
    std::lock_guard<std::mutex> lock(mu);
    if (of_a_foreign_run(sample.run_id())) continue;
    if constexpr (std::is_same_v<Sample, isac::msg::Observation>) {
      handle(sample);
    } else {
      handle_batch(sample);
    }
  }
}

bool Agent::Impl::of_a_foreign_run(uint64_t run_id) {
  if (runs.may_serve(run_id, std::chrono::steady_clock::now())) return false;
  if (++counters.foreign_observations <= 20 || counters.foreign_observations % 1000 == 0) {
    dds::log_line("observation of run " + std::to_string(run_id) + " (another twin?) ignored while serving run " +
                  std::to_string(current_run) + " (" + std::to_string(counters.foreign_observations) + " so far)");
  }
  return true;
}

bool Agent::Impl::enter_run(uint64_t run_id) {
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
  runs.enter(run_id, std::chrono::steady_clock::now());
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

void Agent::Impl::handle(const isac::msg::Observation& obs) {
  handle_one({{obs.run_id(), obs.episode(), obs.step()}, obs.seed(), obs.uav_id(), &obs, nullptr});
}

void Agent::Impl::handle_batch(const isac::msg::ObservationBatch& batch) {
  const dds::WireStep at = dds::step_of(batch);
  for (int uav : served) {
    if (uav >= batch.num_uavs()) break;
    if (!handle_one({at, batch.seed(), uav, nullptr, &batch})) break;
  }
}

bool Agent::Impl::handle_one(const ObservationRef& ref) {
  if (!action_writer) return false;
  const int uav = ref.uav;
  if (!served.count(uav)) {
    ++counters.rejected_observations;
    return true;
  }
  // One answer per step for all served UAVs: a batch that a later step (or run) overtakes
  // is answered as it is; an observation of a step the batch has passed is not.
  const dds::WireStep& at = ref.at;
  if (batch.behind(at)) {
    ++counters.stale_observations;
    return true;
  }
  if (batch.overtaken_by(at)) answer_batch();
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
  DecisionBatch::Slot* slot = batch.enter(uav, at, ref.batch != nullptr);
  if (!slot) {
    // A copy of an observation already in the batch (the twin re-sent it).
    ++counters.stale_observations;
    return true;
  }
  if (ref.sample) {
    slot->observation.assign(ref.sample->values().begin(), ref.sample->values().end());
    dds::read_adapted(m, *ref.sample, slot->adapted);
  } else {
    const float* values = ref.batch->values().data() + static_cast<size_t>(uav) * m.obs_size;
    slot->observation.assign(values, values + m.obs_size);
    const size_t adapted_floats = static_cast<size_t>(m.num_message_slots) * m.adapted_size;
    const float* adapted = ref.batch->adapted().data() + static_cast<size_t>(uav) * adapted_floats;
    slot->adapted.assign(adapted, adapted + adapted_floats);
  }
  if (batch.size() >= expected_batch_size()) answer_batch();
  return true;
}

size_t Agent::Impl::expected_batch_size() const {
  if (!active) return served.size();
  return static_cast<size_t>(
      std::count_if(served.begin(), served.end(), [&](int id) { return id < active->num_uavs; }));
}

void Agent::Impl::answer_batch() {
  if (batch.size() == 0) return;
  const dds::WireStep batch_at = batch.step();
  const bool batched = batch.batched();
  batch.take(batch_ids, batch_observations, batch_adapted);
  const auto decide_started = std::chrono::steady_clock::now();
  backend->act_batch(batch_ids, batch_observations, batch_adapted, decisions);
  counters.decide_ns += static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - decide_started).count());
  if (batched) {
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

void Agent::Impl::run() {
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return stop_requested; });
  // The last status reaches the matched twins before the participant goes (bounded): a
  // twin that found this agent answering another's UAV names it from that status.
  fdds::DataWriter* last_status = status_writer;
  lock.unlock();
  if (last_status) last_status->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));
}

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
