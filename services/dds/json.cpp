#include "services/dds/json.hpp"

#include <cmath>

#include "services/dds/counters.hpp"

namespace isac::dds {

using nlohmann::json;

namespace {

json vec3(const isac::msg::Vec3& v) { return {{"x_m", v.x_m()}, {"y_m", v.y_m()}, {"z_m", v.z_m()}}; }

}  // namespace

json finite_or_null(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

json to_json(const isac::msg::TwinCounters& c) {
  json out = json::object();
  for (const auto& f : kTwinCounterFields) out[f.name] = f.value(c);
  return out;
}

json to_json(const isac::msg::ScenarioState& s) {
  json uavs = json::array(), targets = json::array(), bss = json::array(), links = json::array();
  for (const auto& u : s.uavs()) {
    json sensed = json::array();
    for (const auto& l : u.sensed())
      sensed.push_back({{"target", l.target()}, {"bs", l.bs()}, {"snr_db", finite_or_null(l.snr_db())}});
    uavs.push_back({{"id", u.id()},
                    {"position", vec3(u.position())},
                    {"move", u.move()},
                    {"power_index", u.power_index()},
                    {"tx_power_dbm", u.tx_power_dbm()},
                    {"transmitting", u.transmitting()},
                    {"agent_answered", u.agent_answered()},
                    {"sensed_count", u.sensed_count()},
                    {"sensed", sensed}});
  }
  for (const auto& t : s.targets()) {
    targets.push_back({{"id", t.id()},
                       {"position", vec3(t.position())},
                       {"rcs_model", t.rcs_model()},
                       {"rcs_dbsm", finite_or_null(t.rcs_dbsm())},
                       {"sensed_now", t.sensed_now()},
                       {"covered", t.covered()}});
  }
  for (const auto& b : s.base_stations()) bss.push_back({{"id", b.id()}, {"position", vec3(b.position())}});
  for (const auto& l : s.links()) {
    links.push_back({{"tx", l.tx()}, {"rx", l.rx()}, {"sinr_db", finite_or_null(l.sinr_db())}, {"status", l.status()}});
  }
  const auto& m = s.metrics();
  return {{"run_id", s.run_id()},
          {"episode", s.episode()},
          {"step", s.step()},
          {"done", s.done()},
          {"time_s", s.time_s()},
          {"uavs", uavs},
          {"targets", targets},
          {"base_stations", bss},
          {"links", links},
          {"metrics",
           {{"reward", m.reward()},
            {"reward_db_sum", m.reward_db_sum()},
            {"instant_coverage", m.instant_coverage()},
            {"episode_coverage", m.episode_coverage()},
            {"transmitted", m.transmitted()},
            {"decoded", m.decoded()},
            {"detected", m.detected()},
            {"lost", m.lost()},
            {"sensed_links", m.sensed_links()},
            {"missed_actions", m.missed_actions()},
            {"missing_messages", m.missing_messages()},
            {"step_latency_ms", m.step_latency_ms()}}},
          {"counters", to_json(s.counters())}};
}

const char* kind_name(isac::msg::EpisodeEventKind kind) {
  switch (kind) {
    case isac::msg::EPISODE_STARTED:
      return "episode_started";
    case isac::msg::EPISODE_FINISHED:
      return "episode_finished";
    case isac::msg::RUN_FINISHED:
      return "run_finished";
    case isac::msg::SECOND_WRITER:
      return "second_writer";
  }
  return "unknown";
}

json to_json(const isac::msg::EpisodeEvent& e) {
  json j = {{"run_id", e.run_id()},
            {"kind", kind_name(e.kind())},
            {"episode", e.episode()},
            {"seed", e.seed()},
            {"world_seed", e.world_seed()},
            {"steps", e.steps()},
            {"coverage", e.coverage()},
            {"instant_coverage_mean", e.instant_coverage_mean()},
            {"discounted_reward", e.discounted_reward()},
            {"total_reward", e.total_reward()},
            {"efficiency", e.efficiency()},
            {"missed_actions", e.missed_actions()}};
  if (e.kind() == isac::msg::SECOND_WRITER) {
    j["uav_id"] = e.uav_id();
    j["writer"] = e.writer();
  }
  return j;
}

const char* twin_mode_name(isac::msg::TwinModeKind mode) {
  switch (mode) {
    case isac::msg::TWIN_RUNNING:
      return "running";
    case isac::msg::TWIN_PAUSED:
      return "paused";
    case isac::msg::TWIN_STOPPING:
      return "stopping";
  }
  return "?";
}

json to_json(const isac::msg::TwinMode& m) {
  return {{"run_id", m.run_id()}, {"mode", twin_mode_name(m.mode())}, {"episode", m.episode()}, {"step", m.step()},
          {"pid", m.pid()},       {"participant", m.participant()}};
}

const char* agent_state_name(isac::msg::AgentState state) {
  switch (state) {
    case isac::msg::AGENT_WAITING:
      return "waiting";
    case isac::msg::AGENT_SERVING:
      return "serving";
    case isac::msg::AGENT_REFUSED:
      return "refused";
  }
  return "unknown";
}

json to_json(const isac::msg::AgentStatus& s) {
  return {{"agent", s.agent()},
          {"pid", s.pid()},
          {"participant", s.participant()},
          {"run_id", s.run_id()},
          {"state", agent_state_name(s.state())},
          {"uav_ids", s.uav_ids()},
          {"unserved_uav_ids", s.unserved_uav_ids()},
          {"reason", s.reason()},
          {"policy", s.policy()},
          {"policy_sha256", s.policy_sha256()},
          {"policy_run_id", s.policy_run_id()},
          {"policy_from_episode", s.policy_from_episode()}};
}

json to_json(const isac::msg::ScenarioInfo& i) {
  return {{"run_id", i.run_id()},           {"seed", i.seed()},           {"config_bytes", i.config_json().size()},
          {"num_uavs", i.num_uavs()},       {"obs_size", i.obs_size()},   {"message_size", i.message_size()},
          {"num_powers", i.num_powers()},   {"max_steps", i.max_steps()}, {"step_s", i.step_s()},
          {"deadline_ms", i.deadline_ms()}, {"realtime", i.realtime()},   {"rcs_model_names", i.rcs_model_names()}};
}

}  // namespace isac::dds
