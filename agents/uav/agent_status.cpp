// What an agent tells and is told about runs (agent_impl.hpp): its isac/agent_status, the
// twins' modes and episode events, isac/policy offers, and the UAVs it cannot serve.
#include <unistd.h>

#include "agents/uav/agent_impl.hpp"
#include "agents/uav/uav_ids.hpp"

namespace isac::uav {

using RC = eprosima::fastrtps::types::ReturnCode_t;

void Agent::Impl::on_policy(fdds::DataReader* reader) {
  isac::msg::PolicyOffer offer;
  fdds::SampleInfo si;
  while (reader->take_next_sample(&offer, &si) == RC::RETCODE_OK) {
    if (si.valid_data) take_offer(offer);
  }
}

void Agent::Impl::take_offer(const isac::msg::PolicyOffer& offer) {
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

void Agent::Impl::switch_to_offer_at(const dds::WireStep& at) {
  if (!offered || offered->run_id != at.run_id || at.episode < offered->from_episode) return;
  answer_batch();  // with the policy its observations were reset for
  playing = std::move(offered);
  backend = std::move(playing->backend);
  active = playing->model.get();
  tracks.clear();
  dds::log_line("run " + std::to_string(at.run_id) + ": playing policy " + playing->name + " from episode " +
                std::to_string(at.episode));
}

void Agent::Impl::note_unknown_ids(const isac::msg::ScenarioInfo& info) {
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

void Agent::Impl::refuse_run(uint64_t run_id, const std::string& reason) {
  if (!refused_runs.insert(run_id).second) return;
  if (unserved_runs.insert(run_id).second) ++counters.unserved_runs;
  dds::log_line("cannot serve run " + std::to_string(run_id) + ": " + reason);
  status_run = run_id;
  status_state = isac::msg::AGENT_REFUSED;
  status_reason = reason;
  publish_status();
}

void Agent::Impl::drop_uav(uint64_t run_id, int uav) {
  if (!served.erase(uav)) return;
  if (unserved_runs.insert(run_id).second) ++counters.unserved_runs;
  const std::string reason = "UAV " + std::to_string(uav) + " is served by another agent (the twin keeps it)";
  dds::log_line("run " + std::to_string(run_id) + ": " + reason + "; no longer serving it");
  status_run = run_id;
  status_reason = status_reason.empty() ? reason : status_reason + "; " + reason;
  dropped.push_back(uav);
  publish_status();
  batch.remove(uav);
  if (batch.size() > 0 && batch.size() >= expected_batch_size()) answer_batch();
}

void Agent::Impl::note_serving() {
  if (status_run == current_run && status_state == isac::msg::AGENT_SERVING) return;
  if (status_run != current_run) status_reason.clear();
  status_run = current_run;
  status_num_uavs = active->num_uavs;
  status_state = isac::msg::AGENT_SERVING;
  publish_status();
}

void Agent::Impl::publish_status() {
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

void Agent::Impl::on_twin_mode(fdds::DataReader* reader) {
  isac::msg::TwinMode m;
  fdds::SampleInfo si;
  while (reader->take_next_sample(&m, &si) == RC::RETCODE_OK) {
    std::lock_guard<std::mutex> lock(mu);
    RunMode mode = RunMode::kGone;
    uint64_t run_id = 0;
    if (si.valid_data) {
      run_id = m.run_id();
      mode_instances[si.instance_handle] = run_id;
      mode = m.mode() == isac::msg::TWIN_PAUSED     ? RunMode::kPaused
             : m.mode() == isac::msg::TWIN_STOPPING ? RunMode::kStopping
                                                    : RunMode::kRunning;
    } else {
      auto it = mode_instances.find(si.instance_handle);
      if (it == mode_instances.end() || si.instance_state == fdds::ALIVE_INSTANCE_STATE) continue;
      run_id = it->second;
      mode_instances.erase(it);
    }
    if (runs.mode(run_id) == mode) continue;
    runs.set_mode(run_id, mode);
    if (run_id == current_run || dds::log_verbose()) {
      dds::log_line("run " + std::to_string(run_id) + " is " + run_mode_name(mode));
    }
  }
}

void Agent::Impl::on_episode(fdds::DataReader* reader) {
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
      runs.finished(current_run);
      dds::log_line("run " + std::to_string(e.run_id()) + " finished after " + std::to_string(e.episode()) +
                    " episode(s)");
      if (options.once) {
        stop_requested = true;
        cv.notify_all();
      }
    }
  }
}

}  // namespace isac::uav
