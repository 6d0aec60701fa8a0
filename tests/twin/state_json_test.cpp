// twin::state_json_text against dds::to_json(state).dump(): byte for byte equal on the states
// of whole episodes of the paper scenario under random actions (transmitting and silent
// UAVs, links, covered targets), with lockstep fields and counters set, and with non-finite
// numbers (which both write as null), so GET /api/v1/state and the stream serve what they
// served before the tree-free writer. Each UAV's published sensed links (target, BS, SNR) are
// the world model's: sensed_count of them, strongest first, each SNR the link budget of that
// (BS, target, UAV) triple at the state's positions and RCS, at or above the threshold.
#include "services/twin/state_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "services/dds/counters.hpp"
#include "services/dds/json.hpp"
#include "services/dds/wire.hpp"
#include "services/sim/config.hpp"
#include "services/sim/sensing.hpp"
#include "services/sim/world.hpp"

namespace {

TEST(StateJsonTextTest, EqualsTheJsonTreesDumpOnWholeEpisodes) {
  const isac::sim::Model model =
      isac::sim::make_model(isac::sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json"));
  isac::sim::BatchState state = isac::sim::make_batch_state(model, 1);
  isac::sim::BatchActions actions = isac::sim::make_batch_actions(model, 1);
  std::vector<uint8_t> answered(static_cast<size_t>(model.num_uavs), 1);
  std::mt19937_64 rng(5);
  isac::msg::ScenarioState frame;
  size_t compared = 0, with_links = 0;
  for (uint64_t episode = 0; episode < 3; ++episode) {
    isac::sim::reset_env(model, state, 0, 100 + episode);
    while (!state.done[0]) {
      for (int m = 0; m < model.num_uavs; ++m) {
        actions.move[static_cast<size_t>(m)] = static_cast<int>(rng() % (isac::sim::kNumMoves + 1));
        actions.power[static_cast<size_t>(m)] = static_cast<int>(rng() % (model.num_powers + 1)) - 1;
        answered[static_cast<size_t>(m)] = rng() % 5 != 0;
      }
      isac::sim::step_env(model, state, actions, 0);
      isac::dds::fill_state(model, state, actions, answered, frame);
      frame.run_id(rng());
      frame.episode(static_cast<uint32_t>(episode));
      frame.metrics().missed_actions(static_cast<int32_t>(rng() % 3));
      frame.metrics().step_latency_ms(rng() % 4 == 0 ? -1.0 : static_cast<double>(rng() % 100000) / 7.0);
      isac::msg::TwinCounters counters;
      for (const auto& f : isac::dds::kTwinCounterFields) f.field(counters) = rng() >> (rng() % 64);
      frame.counters(counters);
      ASSERT_EQ(isac::twin::state_json_text(frame), isac::dds::to_json(frame).dump())
          << "episode " << episode << " step " << frame.step();
      ++compared;
      with_links += !frame.links().empty();
    }
  }
  EXPECT_GT(compared, 200u);
  EXPECT_GT(with_links, 100u) << "the states must have links to compare";
  // Non-finite numbers (a silent sender's SINR, a broken metric) are null in both.
  frame.metrics().reward(std::numeric_limits<double>::quiet_NaN());
  frame.metrics().step_latency_ms(std::numeric_limits<double>::infinity());
  frame.time_s(-std::numeric_limits<double>::infinity());
  if (!frame.targets().empty()) frame.targets()[0].rcs_dbsm(std::numeric_limits<double>::quiet_NaN());
  if (!frame.uavs().empty()) frame.uavs()[0].position().x_m(-0.0);
  const std::string text = isac::twin::state_json_text(frame);
  EXPECT_EQ(text, isac::dds::to_json(frame).dump());
  EXPECT_NE(text.find("\"reward\":null"), std::string::npos);
  // And the empty state (before any step).
  EXPECT_EQ(isac::twin::state_json_text(isac::msg::ScenarioState{}),
            isac::dds::to_json(isac::msg::ScenarioState{}).dump());
}

// The SNR (dB) of `link` of `uav` in `frame` from the state's own positions and RCS.
double link_snr_db(const isac::sim::Model& model, const isac::msg::ScenarioState& frame, const isac::msg::UavState& uav,
                   const isac::msg::SensedLink& link) {
  const auto point = [](const isac::msg::Vec3& v) { return isac::sim::Vec3{v.x_m(), v.y_m(), v.z_m()}; };
  const auto& c = model.config;
  const double floor_m = c.sensing.min_distance_m;
  const auto& target = frame.targets().at(static_cast<size_t>(link.target()));
  const auto& bs = frame.base_stations().at(static_cast<size_t>(link.bs()));
  const double d_bt = std::max(isac::sim::distance_m(point(bs.position()), point(target.position())), floor_m);
  const double d_tu = std::max(isac::sim::distance_m(point(target.position()), point(uav.position())), floor_m);
  return isac::sim::sensing_snr_db(isac::sim::sensing_budget_db(c.sensing, c.uav.gain_dbi), target.rcs_dbsm(), d_bt,
                                   d_tu);
}

TEST(StateJsonTextTest, EachUavsSensedLinksAreTheWorldModels) {
  const isac::sim::Model model =
      isac::sim::make_model(isac::sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json"));
  isac::sim::BatchState state = isac::sim::make_batch_state(model, 1);
  isac::sim::BatchActions actions = isac::sim::make_batch_actions(model, 1);
  std::vector<uint8_t> answered(static_cast<size_t>(model.num_uavs), 1);
  std::mt19937_64 rng(9);
  isac::msg::ScenarioState frame;
  size_t links = 0;
  isac::sim::reset_env(model, state, 0, 77);
  while (!state.done[0]) {
    for (int m = 0; m < model.num_uavs; ++m) {
      actions.move[static_cast<size_t>(m)] = static_cast<int>(rng() % (isac::sim::kNumMoves + 1));
      actions.power[static_cast<size_t>(m)] = -1;
    }
    isac::sim::step_env(model, state, actions, 0);
    isac::dds::fill_state(model, state, actions, answered, frame);
    for (const auto& u : frame.uavs()) {
      ASSERT_EQ(static_cast<int>(u.sensed().size()), u.sensed_count()) << "step " << frame.step();
      ASSERT_LE(static_cast<int>(u.sensed().size()), model.config.uav.q_max);
      for (size_t k = 0; k < u.sensed().size(); ++k) {
        const auto& l = u.sensed()[k];
        EXPECT_NEAR(l.snr_db(), link_snr_db(model, frame, u, l), 1e-6) << "UAV " << u.id() << " link " << k;
        EXPECT_GE(l.snr_db(), model.config.sensing.threshold_db);
        if (k > 0) {
          EXPECT_GE(u.sensed()[k - 1].snr_db(), l.snr_db()) << "strongest first";
        }
        EXPECT_TRUE(frame.targets()[static_cast<size_t>(l.target())].sensed_now());
        ++links;
      }
    }
    const nlohmann::json j = nlohmann::json::parse(isac::twin::state_json_text(frame));
    for (size_t m = 0; m < frame.uavs().size(); ++m) {
      ASSERT_EQ(j["uavs"][m]["sensed"].size(), frame.uavs()[m].sensed().size());
    }
  }
  EXPECT_GT(links, 50u) << "the episode must sense links to compare";
}

}  // namespace
