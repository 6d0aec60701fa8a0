// The wire conversions and the twin's answer table without DDS: a world model's observations
// and adapted messages survive sim -> sample -> sim unchanged, an agent's decision survives
// Action/Message sample -> answer table -> world actions, the scenario sample rebuilds the
// same model, and the counters table names every field in its JSON.
#include "services/dds/wire.hpp"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "services/dds/counters.hpp"
#include "services/dds/json.hpp"
#include "services/sim/config.hpp"
#include "services/twin/answers.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using testing::paper_config_path;

sim::Model paper_model() { return sim::make_model(sim::load_config(paper_config_path())); }

// Steps environment 0 a few times with every UAV transmitting at a random power, so that the
// adapted messages hold decoded, detected and lost links.
void play(const sim::Model& model, sim::BatchState& state, int steps) {
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> move(0, sim::kHoverMove), power(0, model.num_powers - 1);
  std::uniform_real_distribution<float> value(-1.0f, 1.0f);
  sim::reset_env(model, state, 0, 17);
  for (int k = 0; k < steps; ++k) {
    for (int m = 0; m < model.num_uavs; ++m) {
      actions.move[m] = move(rng);
      actions.power[m] = power(rng);
    }
    for (auto& v : actions.message) v = value(rng);
    sim::step_env(model, state, actions, 0);
  }
}

TEST(WireTest, ObservationAndAdaptedMessagesRoundTrip) {
  const sim::Model model = paper_model();
  const int M = model.num_uavs;
  sim::BatchState state = sim::make_batch_state(model, 1);
  play(model, state, 12);
  int decoded = 0, not_decoded = 0;
  isac::msg::Observation obs;
  std::vector<float> adapted;
  for (int uav = 0; uav < M; ++uav) {
    dds::fill_observation(model, state, uav, {42, 3, 12}, 9, obs);
    EXPECT_EQ(dds::observation_misfit(model, obs), "");
    EXPECT_EQ(obs.uav_id(), uav);
    EXPECT_EQ(obs.run_id(), 42u);
    EXPECT_EQ(obs.episode(), 3u);
    EXPECT_EQ(obs.step(), 12u);
    EXPECT_EQ(obs.seed(), 9u);
    const float* want_obs = &state.obs[static_cast<size_t>(uav) * model.obs_size];
    EXPECT_EQ(obs.values(), std::vector<float>(want_obs, want_obs + model.obs_size));
    dds::read_adapted(model, obs, adapted);
    const size_t row = static_cast<size_t>(M - 1) * model.adapted_size;
    const float* want = &state.adapted[static_cast<size_t>(uav) * row];
    EXPECT_EQ(adapted, std::vector<float>(want, want + row)) << "UAV " << uav;
    for (int slot = 0; slot < M - 1; ++slot) {
      const auto& a = obs.messages()[slot];
      EXPECT_EQ(a.sender(), slot < uav ? slot : slot + 1);
      const double sinr = state.sinr_db[static_cast<size_t>(a.sender()) * M + uav];
      EXPECT_TRUE(a.sinr_db() == sinr || (std::isnan(sinr) && std::isnan(a.sinr_db())));
      (a.status() == static_cast<int>(sim::LinkStatus::kDecoded) ? decoded : not_decoded)++;
    }
  }
  // The round trip covered both kinds of link.
  EXPECT_GT(decoded, 0);
  EXPECT_GT(not_decoded, 0);
}

TEST(WireTest, MisfitNamesTheSize) {
  const sim::Model model = paper_model();
  sim::BatchState state = sim::make_batch_state(model, 1);
  play(model, state, 1);
  isac::msg::Observation obs;
  dds::fill_observation(model, state, 0, {1, 0, 1}, 1, obs);
  obs.values().pop_back();
  EXPECT_EQ(dds::observation_misfit(model, obs), "values size = " + std::to_string(model.obs_size - 1) + ": expected " +
                                                     std::to_string(model.obs_size) + " (obs_size)");
  dds::fill_observation(model, state, 0, {1, 0, 1}, 1, obs);
  obs.messages()[1].values().push_back(0);
  EXPECT_EQ(dds::observation_misfit(model, obs), "messages[1] values size = " + std::to_string(model.message_size + 1) +
                                                     ": expected " + std::to_string(model.message_size) +
                                                     " (message_size)");
  obs.messages().pop_back();
  EXPECT_NE(dds::observation_misfit(model, obs).find("messages size = "), std::string::npos);
  obs.uav_id(model.num_uavs);
  EXPECT_NE(dds::observation_misfit(model, obs).find("uav_id = " + std::to_string(model.num_uavs) + ": expected"),
            std::string::npos);
}

TEST(WireTest, ObservationBatchCarriesWhatThePerUavSamplesCarry) {
  // isac-twin --batched: UAV u's slice of the batch is exactly its per-UAV observation.
  const sim::Model model = paper_model();
  const int M = model.num_uavs, slots = model.num_message_slots, as = model.adapted_size;
  sim::BatchState state = sim::make_batch_state(model, 1);
  play(model, state, 12);
  isac::msg::ObservationBatch batch;
  dds::fill_observation_batch(model, state, {42, 3, 12}, 9, batch);
  EXPECT_EQ(dds::observation_batch_misfit(model, batch), "");
  EXPECT_EQ(dds::step_of(batch).run_id, 42u);
  EXPECT_EQ(dds::step_of(batch).episode, 3u);
  EXPECT_EQ(dds::step_of(batch).step, 12u);
  EXPECT_EQ(batch.seed(), 9u);
  isac::msg::Observation obs;
  std::vector<float> adapted;
  for (int uav = 0; uav < M; ++uav) {
    dds::fill_observation(model, state, uav, {42, 3, 12}, 9, obs);
    dds::read_adapted(model, obs, adapted);
    const std::vector<float> values(batch.values().begin() + uav * model.obs_size,
                                    batch.values().begin() + (uav + 1) * model.obs_size);
    EXPECT_EQ(values, obs.values()) << "UAV " << uav;
    const std::vector<float> batch_adapted(batch.adapted().begin() + uav * slots * as,
                                           batch.adapted().begin() + (uav + 1) * slots * as);
    EXPECT_EQ(batch_adapted, adapted) << "UAV " << uav;
    for (int slot = 0; slot < slots; ++slot) {
      EXPECT_EQ(batch.sinr_db()[uav * slots + slot], static_cast<float>(obs.messages()[slot].sinr_db()));
    }
  }
  // Sizes that do not fit name the field.
  isac::msg::ObservationBatch bad = batch;
  bad.values().pop_back();
  EXPECT_NE(dds::observation_batch_misfit(model, bad).find("values size = "), std::string::npos);
  bad = batch;
  bad.num_uavs(M + 1);
  EXPECT_NE(dds::observation_batch_misfit(model, bad).find("num_uavs = 6: expected 5"), std::string::npos);
  bad = batch;
  bad.adapted().push_back(0.0f);
  EXPECT_NE(dds::observation_batch_misfit(model, bad).find("adapted size = "), std::string::npos);
}

TEST(WireTest, AnswerBatchEntriesAreThePerUavAnswers) {
  const sim::Model model = paper_model();
  const int s = model.message_size;
  isac::msg::AnswerBatch batch;
  batch.run_id(42);
  batch.episode(3);
  batch.step(12);
  std::vector<float> m1(s, 0.25f), m4(s, -0.5f);
  dds::add_answer(1, 7, 2, m1, batch);
  dds::add_answer(4, sim::kHoverMove, sim::kSilentPower, m4, batch);
  EXPECT_EQ(dds::answer_batch_misfit(model, batch), "");
  isac::msg::Action action;
  isac::msg::Message message;
  dds::answer_of(model, batch, 1, action, message);
  isac::msg::Action want_action;
  isac::msg::Message want_message;
  dds::fill_action(4, {42, 3, 12}, sim::kHoverMove, sim::kSilentPower, want_action);
  dds::fill_message(4, {42, 3, 12}, m4, want_message);
  EXPECT_EQ(action, want_action);
  EXPECT_EQ(message, want_message);
  batch.messages().pop_back();
  EXPECT_NE(dds::answer_batch_misfit(model, batch).find("messages size = 47: expected 48"), std::string::npos)
      << dds::answer_batch_misfit(model, batch);
  batch.moves().pop_back();
  EXPECT_NE(dds::answer_batch_misfit(model, batch).find("expected 2 (uav_ids size)"), std::string::npos);
}

TEST(WireTest, DecisionsRoundTripThroughTheAnswerTable) {
  const sim::Model model = paper_model();
  const int M = model.num_uavs, s = model.message_size;
  AnswerTable table(M, s);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  std::vector<uint8_t> answered(M, 0);
  table.clear();
  std::vector<std::vector<float>> sent(M);
  isac::msg::Action action;
  isac::msg::Message message;
  int completed_all = 0;
  for (int m = 0; m < M; ++m) {
    sent[m].resize(s);
    for (int i = 0; i < s; ++i) sent[m][i] = 0.25f * m - 0.01f * i;
    const int power = m % 2 == 0 ? m % model.num_powers : sim::kSilentPower;
    dds::fill_message(m, {7, 1, 4}, sent[m], message);
    EXPECT_EQ(message.sender(), m);
    EXPECT_EQ(message.step(), 4u);
    dds::fill_action(m, {7, 1, 4}, m % (sim::kHoverMove + 1), power, action);
    EXPECT_EQ(action.uav_id(), m);
    EXPECT_EQ(action.run_id(), 7u);
    if (table.record(message) == Recorded::kCompletedAll) ++completed_all;
    if (table.record(action) == Recorded::kCompletedAll) ++completed_all;
    EXPECT_EQ(table.record(action), Recorded::kDuplicate);
  }
  EXPECT_TRUE(table.all_complete());
  EXPECT_EQ(completed_all, 1);
  const AnswerGaps gaps = table.apply(actions, answered);
  EXPECT_EQ(gaps.missed_actions, 0);
  EXPECT_EQ(gaps.missing_messages, 0);
  for (int m = 0; m < M; ++m) {
    EXPECT_EQ(actions.move[m], m % (sim::kHoverMove + 1));
    EXPECT_EQ(actions.power[m], m % 2 == 0 ? m % model.num_powers : sim::kSilentPower);
    EXPECT_EQ(std::vector<float>(actions.message.begin() + m * s, actions.message.begin() + (m + 1) * s), sent[m]);
    EXPECT_EQ(answered[m], 1);
  }
  // A new step: UAV 0 transmits without its message, the others stay silent.
  table.clear();
  dds::fill_action(0, {7, 1, 5}, 2, 0, action);
  EXPECT_EQ(table.record(action), Recorded::kAccepted);
  EXPECT_FALSE(table.all_complete());
  const AnswerGaps late = table.apply(actions, answered);
  EXPECT_EQ(late.missed_actions, M - 1);
  EXPECT_EQ(late.missing_messages, 1);
  EXPECT_EQ(actions.move[0], 2);
  EXPECT_EQ(actions.power[0], sim::kSilentPower);
  EXPECT_EQ(actions.move[1], sim::kHoverMove);
  EXPECT_EQ(answered[1], 0);
}

TEST(WireTest, ScenarioRoundTrip) {
  const sim::Model model = paper_model();
  const isac::msg::ScenarioInfo info = dds::scenario_info(model, 5, 6, 200, true);
  EXPECT_EQ(info.num_uavs(), model.num_uavs);
  EXPECT_EQ(info.deadline_ms(), 200u);
  EXPECT_TRUE(info.realtime());
  const sim::Model back = dds::model_of(info);
  EXPECT_EQ(back.num_uavs, model.num_uavs);
  EXPECT_EQ(back.obs_size, model.obs_size);
  EXPECT_EQ(back.message_size, model.message_size);
  EXPECT_EQ(back.num_powers, model.num_powers);
  EXPECT_EQ(back.config.source, model.config.source);
}

TEST(CountersTableTest, JsonHasEveryFieldByName) {
  isac::msg::TwinCounters c;
  uint64_t v = 1;
  for (const auto& f : dds::kTwinCounterFields) f.field(c) = v++;
  const nlohmann::json j = dds::to_json(c);
  EXPECT_EQ(j.size(), dds::kTwinCounterFields.size());
  EXPECT_EQ(j["steps"], 1);
  EXPECT_EQ(j["samples_rejected"], 14);
  EXPECT_EQ(c.resent_observations(), 11u);
  for (const auto& f : dds::kTwinCounterFields) EXPECT_GT(std::string(f.help).size(), 5u) << f.name;
}

}  // namespace
}  // namespace isac::twin
