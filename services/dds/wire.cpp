#include "services/dds/wire.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::dds {

void fill_observation(const sim::Model& model, const sim::BatchState& state, int uav, const WireStep& at, uint64_t seed,
                      isac::msg::Observation& out) {
  const int M = model.num_uavs, s = model.message_size, as = model.adapted_size, slots = model.num_message_slots;
  out.uav_id(uav);
  out.run_id(at.run_id);
  out.episode(at.episode);
  out.step(at.step);
  out.seed(seed);
  const float* obs = &state.obs[static_cast<size_t>(uav) * model.obs_size];
  out.values().assign(obs, obs + model.obs_size);
  out.messages().resize(slots);
  for (int slot = 0; slot < slots; ++slot) {
    const float* a = &state.adapted[(static_cast<size_t>(uav) * slots + slot) * as];
    auto& am = out.messages()[slot];
    const int sender = static_cast<int>(a[sim::adapted_sender_offset(s)]);
    am.sender(sender);
    am.status(static_cast<int32_t>(a[sim::adapted_status_offset(s)]));
    am.sinr_db(state.sinr_db[static_cast<size_t>(sender) * M + uav]);
    am.values().assign(a, a + s);
  }
}

std::string observation_misfit(const sim::Model& model, const isac::msg::Observation& obs) {
  const int M = model.num_uavs;
  if (obs.uav_id() < 0 || obs.uav_id() >= M) {
    return "uav_id = " + std::to_string(obs.uav_id()) + ": expected 0.." + std::to_string(M - 1) + " (num_uavs " +
           std::to_string(M) + ")";
  }
  if (static_cast<int>(obs.values().size()) != model.obs_size) {
    return "values size = " + std::to_string(obs.values().size()) + ": expected " + std::to_string(model.obs_size) +
           " (obs_size)";
  }
  if (static_cast<int>(obs.messages().size()) != model.num_message_slots) {
    return "messages size = " + std::to_string(obs.messages().size()) + ": expected " +
           std::to_string(model.num_message_slots) +
           (model.num_message_slots == M - 1 ? " (num_uavs - 1)" : " (comm.max_received_messages)");
  }
  for (size_t i = 0; i < obs.messages().size(); ++i) {
    const size_t n = obs.messages()[i].values().size();
    if (static_cast<int>(n) != model.message_size) {
      return "messages[" + std::to_string(i) + "] values size = " + std::to_string(n) + ": expected " +
             std::to_string(model.message_size) + " (message_size)";
    }
  }
  return "";
}

void read_adapted(const sim::Model& model, const isac::msg::Observation& obs, std::vector<float>& adapted) {
  const int slots = model.num_message_slots, s = model.message_size;
  adapted.resize(static_cast<size_t>(slots) * model.adapted_size);
  for (int slot = 0; slot < slots; ++slot) {
    const auto& a = obs.messages()[slot];
    float* dst = &adapted[static_cast<size_t>(slot) * model.adapted_size];
    std::copy(a.values().begin(), a.values().end(), dst);
    dst[sim::adapted_status_offset(s)] = static_cast<float>(a.status());
    dst[sim::adapted_sender_offset(s)] = static_cast<float>(a.sender());
  }
}

void fill_observation_batch(const sim::Model& model, const sim::BatchState& state, const WireStep& at, uint64_t seed,
                            isac::msg::ObservationBatch& out) {
  const int M = model.num_uavs, s = model.message_size, as = model.adapted_size, slots = model.num_message_slots;
  out.run_id(at.run_id);
  out.episode(at.episode);
  out.step(at.step);
  out.seed(seed);
  out.num_uavs(M);
  out.slots(slots);
  const size_t obs_floats = static_cast<size_t>(M) * model.obs_size;
  const size_t adapted_floats = static_cast<size_t>(M) * slots * as;
  out.values().assign(state.obs.begin(), state.obs.begin() + static_cast<std::ptrdiff_t>(obs_floats));
  out.adapted().assign(state.adapted.begin(), state.adapted.begin() + static_cast<std::ptrdiff_t>(adapted_floats));
  out.sinr_db().resize(static_cast<size_t>(M) * slots);
  for (int uav = 0; uav < M; ++uav) {
    for (int slot = 0; slot < slots; ++slot) {
      const size_t at_slot = static_cast<size_t>(uav) * slots + slot;
      const int sender = static_cast<int>(state.adapted[at_slot * as + sim::adapted_sender_offset(s)]);
      out.sinr_db()[at_slot] = static_cast<float>(state.sinr_db[static_cast<size_t>(sender) * M + uav]);
    }
  }
}

std::string observation_batch_misfit(const sim::Model& model, const isac::msg::ObservationBatch& batch) {
  const int M = model.num_uavs, slots = model.num_message_slots;
  const auto expected = [](const std::string& field, size_t got, size_t want, const std::string& why) {
    return field + " = " + std::to_string(got) + ": expected " + std::to_string(want) + " (" + why + ")";
  };
  if (batch.num_uavs() != M) return expected("num_uavs", batch.num_uavs(), M, "the scenario's UAVs");
  if (batch.slots() != slots) {
    return expected("slots", batch.slots(), slots, slots == M - 1 ? "num_uavs - 1" : "comm.max_received_messages");
  }
  if (batch.values().size() != static_cast<size_t>(M) * model.obs_size) {
    return expected("values size", batch.values().size(), static_cast<size_t>(M) * model.obs_size,
                    "num_uavs * obs_size");
  }
  if (batch.adapted().size() != static_cast<size_t>(M) * slots * model.adapted_size) {
    return expected("adapted size", batch.adapted().size(), static_cast<size_t>(M) * slots * model.adapted_size,
                    "num_uavs * slots * (message_size + 2)");
  }
  if (batch.sinr_db().size() != static_cast<size_t>(M) * slots) {
    return expected("sinr_db size", batch.sinr_db().size(), static_cast<size_t>(M) * slots, "num_uavs * slots");
  }
  return "";
}

void add_answer(int uav, int move, int power_index, std::span<const float> message, isac::msg::AnswerBatch& out) {
  out.uav_ids().push_back(uav);
  out.moves().push_back(move);
  out.power_indices().push_back(power_index);
  out.messages().insert(out.messages().end(), message.begin(), message.end());
}

std::string answer_batch_misfit(const sim::Model& model, const isac::msg::AnswerBatch& batch) {
  const size_t n = batch.uav_ids().size();
  if (batch.moves().size() != n || batch.power_indices().size() != n) {
    return "moves size = " + std::to_string(batch.moves().size()) +
           ", power_indices size = " + std::to_string(batch.power_indices().size()) + ": expected " +
           std::to_string(n) + " (uav_ids size)";
  }
  if (batch.messages().size() != n * model.message_size) {
    return "messages size = " + std::to_string(batch.messages().size()) + ": expected " +
           std::to_string(n * model.message_size) + " (uav_ids size * message_size)";
  }
  return "";
}

void answer_of(const sim::Model& model, const isac::msg::AnswerBatch& batch, size_t i, isac::msg::Action& action,
               isac::msg::Message& message) {
  const WireStep at{batch.run_id(), batch.episode(), batch.step()};
  const int uav = batch.uav_ids()[i];
  fill_action(uav, at, batch.moves()[i], batch.power_indices()[i], action);
  const float* m = batch.messages().data() + i * model.message_size;
  fill_message(uav, at, std::span<const float>(m, static_cast<size_t>(model.message_size)), message);
}

void fill_action(int uav, const WireStep& at, int move, int power_index, isac::msg::Action& out) {
  out.uav_id(uav);
  out.run_id(at.run_id);
  out.episode(at.episode);
  out.step(at.step);
  out.move(move);
  out.power_index(power_index);
}

void fill_message(int uav, const WireStep& at, std::span<const float> values, isac::msg::Message& out) {
  out.sender(uav);
  out.run_id(at.run_id);
  out.episode(at.episode);
  out.step(at.step);
  out.values().assign(values.begin(), values.end());
}

isac::msg::ScenarioInfo scenario_info(const sim::Model& model, uint64_t run_id, uint64_t seed, uint32_t deadline_ms,
                                      bool realtime, const std::string& label) {
  isac::msg::ScenarioInfo info;
  info.run_id(run_id);
  info.seed(seed);
  info.config_json(model.config.source.dump());
  info.num_uavs(model.num_uavs);
  info.obs_size(model.obs_size);
  info.message_size(model.message_size);
  info.num_powers(model.num_powers);
  info.max_steps(static_cast<uint32_t>(model.config.episode.max_steps));
  info.step_s(model.config.episode.step_s);
  info.deadline_ms(deadline_ms);
  info.realtime(realtime);
  for (const auto& t : model.config.targets.models) info.rcs_model_names().push_back(t.name);
  info.label(label);
  return info;
}

sim::Model model_of(const isac::msg::ScenarioInfo& info) {
  return sim::make_model(sim::parse_config(sim::parse_json_text(info.config_json(), "ScenarioInfo.config_json")));
}

void fill_state(const sim::Model& model, const sim::BatchState& state, const sim::BatchActions& actions,
                const std::vector<uint8_t>& answered, isac::msg::ScenarioState& out) {
  const int M = model.num_uavs, q = model.num_targets;
  const auto& c = model.config;
  out.step(static_cast<uint32_t>(state.step[0]));
  out.done(state.done[0] != 0);
  out.time_s(state.step[0] * c.episode.step_s);
  out.uavs().resize(M);
  for (int m = 0; m < M; ++m) {
    auto& u = out.uavs()[m];
    u.id(m);
    u.position().x_m(state.uav_xyz[3 * m]);
    u.position().y_m(state.uav_xyz[3 * m + 1]);
    u.position().z_m(state.uav_xyz[3 * m + 2]);
    u.move(actions.move[m]);
    u.power_index(actions.power[m]);
    u.transmitting(state.transmits[m] != 0);
    u.tx_power_dbm(state.transmits[m] ? state.tx_power_dbm[m] : 0.0);
    u.agent_answered(answered[m] != 0);
    u.sensed_count(state.sensed_count[m]);
    // Link l of the world model's rank order is bs * q + target (env 0's row of UAV m).
    const int qm = c.uav.q_max;
    u.sensed().resize(static_cast<size_t>(state.sensed_count[m]));
    for (int k = 0; k < state.sensed_count[m]; ++k) {
      const int l = state.sensed_link[static_cast<size_t>(m) * qm + k];
      auto& link = u.sensed()[static_cast<size_t>(k)];
      link.bs(l / q);
      link.target(l % q);
      link.snr_db(state.sensed_snr_db[static_cast<size_t>(m) * qm + k]);
    }
  }
  out.targets().resize(q);
  for (int i = 0; i < q; ++i) {
    auto& t = out.targets()[i];
    t.id(i);
    t.position().x_m(state.target_xyz[3 * i]);
    t.position().y_m(state.target_xyz[3 * i + 1]);
    t.position().z_m(state.target_xyz[3 * i + 2]);
    t.rcs_model(state.target_model[i]);
    t.rcs_dbsm(state.target_rcs_dbsm[i]);
    t.sensed_now(state.target_sensed_now[i] != 0);
    t.covered(state.covered[i] != 0);
  }
  out.base_stations().resize(model.num_bs);
  for (int k = 0; k < model.num_bs; ++k) {
    auto& b = out.base_stations()[k];
    b.id(k);
    b.position().x_m(c.base_stations[k].x_m);
    b.position().y_m(c.base_stations[k].y_m);
    b.position().z_m(c.base_stations[k].z_m);
  }
  out.links().clear();
  isac::msg::RadioLink l;
  for (int tx = 0; tx < M; ++tx) {
    if (!state.transmits[tx]) continue;
    for (int rx = 0; rx < M; ++rx) {
      if (rx == tx) continue;
      l.tx(tx);
      l.rx(rx);
      l.sinr_db(state.sinr_db[static_cast<size_t>(tx) * M + rx]);
      l.status(static_cast<int32_t>(state.link_status[static_cast<size_t>(tx) * M + rx]));
      out.links().push_back(l);
    }
  }
  const sim::StepMetrics& sm = state.metrics[0];
  auto& fm = out.metrics();
  fm.reward(sm.reward);
  fm.reward_db_sum(sm.reward_db_sum);
  fm.instant_coverage(sm.instant_coverage);
  fm.episode_coverage(sm.episode_coverage);
  fm.transmitted(sm.transmitted);
  fm.decoded(sm.decoded);
  fm.detected(sm.detected);
  fm.lost(sm.lost);
  fm.sensed_links(sm.sensed_links);
}

}  // namespace isac::dds
