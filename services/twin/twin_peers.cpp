// The twin's callbacks about the other participants and its announcements (twin_impl.hpp).
#include <unistd.h>

#include <stdexcept>
#include <type_traits>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "services/dds/json.hpp"
#include "services/dds/wire.hpp"
#include "services/twin/twin_impl.hpp"

namespace isac::twin {

namespace fdds = eprosima::fastdds::dds;
using RC = eprosima::fastrtps::types::ReturnCode_t;

std::string describe_run(const isac::msg::ScenarioInfo& info) {
  return "run " + std::to_string(info.run_id()) + " (label " + (info.label().empty() ? "?" : info.label()) + ", seed " +
         std::to_string(info.seed()) + ")";
}

// ---- answers ----

template <class Sample>
void Twin::Impl::take(const Sample& sample, const AgentId& agent, const char* kind) {
  std::lock_guard<std::mutex> lock(mu);
  const Taken t = lockstep.take(sample, agent, Clock::now());
  if (t.check.verdict == Verdict::kRejected) {
    const uint64_t rejected = std::is_same_v<Sample, isac::msg::Action> ? lockstep.counters().rejected_actions()
                                                                        : lockstep.counters().rejected_messages();
    if (worth_logging(rejected)) {
      dds::log_line(std::string("rejected ") + kind + ": " + t.check.reason + " (" + std::to_string(rejected) +
                    " rejected so far)");
    }
    return;
  }
  if (t.dropped) {
    if constexpr (std::is_same_v<Sample, isac::msg::Action>) {
      drop_agent(sample.uav_id(), t.first, *t.dropped);
    } else {
      drop_agent(sample.sender(), t.first, *t.dropped);
    }
  }
  if (t.duplicate) {
    if (dds::log_verbose()) {
      dds::log_line(std::string("stale ") + kind + ": " +
                    (t.check.reason.empty() ? std::string("duplicate for the open step") : t.check.reason));
    }
    return;
  }
  if (t.completed_all) cv.notify_all();
}

void Twin::Impl::take_answer(const isac::msg::Action& action, const AgentId& agent) { take(action, agent, "action"); }

void Twin::Impl::take_answer(const isac::msg::Message& message, const AgentId& agent) {
  take(message, agent, "message");
}

void Twin::Impl::reject_batch(const std::string& why) {
  std::lock_guard<std::mutex> lock(mu);
  auto& c = lockstep.counters();
  ++c.received_actions();
  if (worth_logging(++c.rejected_actions())) {
    dds::log_line("rejected answer batch: " + why + " (" + std::to_string(c.rejected_actions()) + " rejected so far)");
  }
}

void Twin::Impl::add_superseded(AnswerKind kind, int64_t delta) {
  if (delta == 0) return;
  std::lock_guard<std::mutex> lock(mu);
  auto& c = lockstep.counters();
  uint64_t& superseded = kind == AnswerKind::kAction ? c.superseded_actions() : c.superseded_messages();
  superseded = static_cast<uint64_t>(static_cast<int64_t>(superseded) + delta);
}

// Agent `second` answers UAV `uav`, which agent `first` serves: logs it and tells `second`
// (an isac/episode SECOND_WRITER event) to stop serving it; the lockstep counted it (mu held).
void Twin::Impl::drop_agent(int uav, const AgentId& first, const AgentId& second) {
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
  e.episode(lockstep.key().episode);
  e.seed(lockstep.run_seed());
  e.uav_id(uav);
  e.writer(dds::guid_prefix_text(second));
  episode_writer->write(&e);
}

// The name of an agent for log lines: its status's "isac-agent[2] pid 4242 (prefix)", or
// its GUID prefix when no status came (mu held).
std::string Twin::Impl::agent_name(const AgentId& agent) const {
  const std::string prefix = dds::guid_prefix_text(agent);
  auto it = agent_names.find(prefix);
  return it == agent_names.end() ? "agent " + prefix : it->second + " (" + prefix + ")";
}

// ---- other participants ----

// Takes scenarios: before this run is published, another run's one names that run in a
// refusal; afterwards each new foreign run is counted and logged.
void Twin::Impl::on_scenario(fdds::DataReader* reader) {
  isac::msg::ScenarioInfo info;
  fdds::SampleInfo si;
  while (reader->take_next_sample(&info, &si) == RC::RETCODE_OK) {
    if (!si.valid_data || info.run_id() == run_id) continue;
    std::lock_guard<std::mutex> lock(mu);
    if (!foreign_runs.insert(info.run_id()).second) continue;
    if (!published) {
      if (!foreign_at_start) foreign_at_start = info;
      foreign_scenarios[info.run_id()] = info;
      cv.notify_all();
      continue;
    }
    note_foreign_twin(info);
  }
}

// Counts and logs another twin's run seen while this one runs (mu held).
void Twin::Impl::note_foreign_twin(const isac::msg::ScenarioInfo& info) {
  ++lockstep.counters().foreign_twins();
  dds::log_line("another twin's " + describe_run(info) + " appeared on domain " + std::to_string(options.domain) +
                ": its agents' answers are counted stale; run " + std::to_string(run_id) + " goes on (" +
                std::to_string(lockstep.counters().foreign_twins()) + " foreign twin(s) so far)");
}

// Takes other twins' isac/twin_mode samples: a live twin's mode that is not stopping is a
// claim on the domain, which run()'s discovery window refuses to share; the claim ends when
// that twin stops or its participant goes (the instance is then no longer alive).
void Twin::Impl::on_twin_mode(fdds::DataReader* reader) {
  isac::msg::TwinMode m;
  fdds::SampleInfo si;
  while (reader->take_next_sample(&m, &si) == RC::RETCODE_OK) {
    // This twin's own mode comes in-process, on the thread that wrote it with mu held: it is
    // skipped before taking the lock (run_id is constant). Its own instance's disposal comes
    // only when the writer is deleted, with the participant, when mu is not held.
    if (si.valid_data && m.run_id() == run_id) continue;
    std::lock_guard<std::mutex> lock(mu);
    if (si.valid_data) {
      claim_instances[si.instance_handle] = m.run_id();
      if (m.mode() == isac::msg::TWIN_STOPPING) {
        foreign_claims.erase(m.run_id());
      } else {
        foreign_claims.insert(m.run_id());
      }
    } else if (si.instance_state != fdds::ALIVE_INSTANCE_STATE) {
      auto it = claim_instances.find(si.instance_handle);
      if (it == claim_instances.end()) continue;
      foreign_claims.erase(it->second);
      claim_instances.erase(it);
    }
    cv.notify_all();
  }
}

// Waits until options.discovery_ms after construction for another live twin's claim on the
// domain (isac/twin_mode); throws naming its run (label and seed from its scenario, which
// comes from the same participant) when one came, else marks this run as published. With
// discovery_ms 0 it does not check: a run seen so far is counted as appeared while running.
void Twin::Impl::refuse_a_shared_domain() {
  std::unique_lock<std::mutex> lock(mu);
  if (options.discovery_ms <= 0) {
    published = true;
    if (foreign_at_start) note_foreign_twin(*foreign_at_start);
    return;
  }
  cv.wait_until(lock, constructed_at + std::chrono::milliseconds(options.discovery_ms),
                [&] { return !foreign_claims.empty() || lockstep.stop_requested(); });
  if (!foreign_claims.empty()) {
    const uint64_t other = *foreign_claims.begin();
    cv.wait_for(lock, std::chrono::seconds(1), [&] { return foreign_scenarios.count(other) > 0; });
    auto it = foreign_scenarios.find(other);
    throw std::runtime_error(
        "domain " + std::to_string(options.domain) + " already has another twin's " +
        (it == foreign_scenarios.end() ? "run " + std::to_string(other) : describe_run(it->second)) +
        ": two twins on one domain corrupt both runs; start this one with another --domain");
  }
  published = true;
}

// Takes agent status samples: remembers each agent's name, and logs (once per agent, run,
// state and reason) what an agent of this run does not serve; counts agents refusing it.
void Twin::Impl::on_agent_status(fdds::DataReader* reader) {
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
    if (s.state() == isac::msg::AGENT_REFUSED && refusing.insert(s.agent()).second) {
      ++lockstep.counters().refusing_agents();
    }
    dds::log_line("agent " + s.agent() + " " +
                  (s.state() == isac::msg::AGENT_REFUSED ? "refuses this run: " : "does not serve every UAV: ") +
                  s.reason());
  }
}

void Twin::Impl::on_control(fdds::DataReader* reader) {
  isac::msg::ControlEvent e;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&e, &info) == RC::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (e.run_id() != 0 && e.run_id() != run_id) continue;
    std::lock_guard<std::mutex> lock(mu);
    const std::string why = e.reason().empty() ? "" : " (" + e.reason() + ")";
    switch (e.kind()) {
      case isac::msg::CONTROL_PAUSE:
        lockstep.set_paused(true);
        dds::log_line("paused by control" + why);
        break;
      case isac::msg::CONTROL_RESUME:
        lockstep.set_paused(false);
        dds::log_line("resumed by control" + why);
        break;
      case isac::msg::CONTROL_STOP:
        lockstep.request_stop();
        dds::log_line("stop requested by control" + why);
        break;
    }
    announce_mode();
    cv.notify_all();
  }
}

// ---- announcements ----

void Twin::Impl::publish_scenario() {
  isac::msg::ScenarioInfo info = dds::scenario_info(
      model, run_id, options.seed, static_cast<uint32_t>(options.deadline_ms), options.realtime, options.label);
  info.batched_samples(transport->batched());
  scenario_writer->write(&info);
}

// Announces the run's mode on isac/twin_mode when it changed: stopping once a stop was asked
// for or the run ends, paused, or running (mu held).
void Twin::Impl::announce_mode() {
  const isac::msg::TwinModeKind mode = lockstep.stop_requested() || ending ? isac::msg::TWIN_STOPPING
                                       : lockstep.paused()                 ? isac::msg::TWIN_PAUSED
                                                                           : isac::msg::TWIN_RUNNING;
  if (!published || (mode_announced && mode == announced_mode)) return;
  mode_announced = true;
  announced_mode = mode;
  isac::msg::TwinMode m;
  m.run_id(run_id);
  m.mode(mode);
  m.episode(lockstep.episode());
  m.step(lockstep.published_step());
  m.pid(static_cast<uint32_t>(::getpid()));
  m.participant(dds::guid_prefix_text(*participant->get()));
  mode_writer->write(&m);
  if (dds::log_verbose()) dds::log_line(std::string("mode ") + dds::twin_mode_name(mode));
}

// Offers `checkpoint` to this run's agents from episode `from_episode` on (mu held).
void Twin::Impl::publish_policy(std::shared_ptr<const PolicyCheckpoint> checkpoint, uint32_t from_episode) {
  policy = std::move(checkpoint);
  policy_from_episode = from_episode;
  policy_confirmed = false;
  isac::msg::PolicyOffer offer = make_policy_offer(*policy, run_id, from_episode);
  policy_writer->write(&offer);
  dds::log_line("offering policy " + policy->name + " (sha256 " + policy->sha256.substr(0, 12) + ", " +
                std::to_string(policy->bytes.size()) + " bytes) from episode " + std::to_string(from_episode));
}

}  // namespace isac::twin
