// The agent's side of one process serving many UAVs, without DDS: `--uav` ranges and mixes
// ("0-49", "0-9,20,30-39") and the errors naming the bad item, and the policy backends'
// batch call (act_batch: one call per step for all served UAVs) deciding as one call per UAV
// does: the scripted backends exactly, the learned one (one forward over the UAVs) with the
// same moves and powers as per-UAV actors and messages within float rounding.
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/uav/agent.hpp"
#include "agents/uav/policy_backend.hpp"
#include "services/sim/config.hpp"
#ifdef ISAC_TEST_WITH_POLICY
#include "agents/policy/policy.hpp"
#endif

namespace isac::uav {
namespace {

// What parse_uav_ids throws for `text` ("" when it throws nothing).
std::string error_of(const std::string& text) {
  try {
    parse_uav_ids(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(UavIdsTest, RangesAndMixesInTheGivenOrder) {
  std::vector<int> fifty(50);
  std::iota(fifty.begin(), fifty.end(), 0);
  EXPECT_EQ(parse_uav_ids("0-49"), fifty);
  std::vector<int> mixed = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 20};
  for (int id = 30; id <= 39; ++id) mixed.push_back(id);
  EXPECT_EQ(parse_uav_ids("0-9,20,30-39"), mixed);
  EXPECT_EQ(parse_uav_ids("4,0,2"), (std::vector<int>{4, 0, 2}));
  EXPECT_EQ(parse_uav_ids("7-7"), (std::vector<int>{7}));
  EXPECT_EQ(parse_uav_ids("990-999").size(), 10u);
}

TEST(UavIdsTest, ErrorsNameTheBadItem) {
  EXPECT_EQ(error_of("5-2"), "5-2: expected LOW-HIGH with LOW <= HIGH");
  EXPECT_EQ(error_of("0-3,2"), "2: UAV id = 2: expected distinct ids (given twice)");
  EXPECT_EQ(error_of("0-3,3-5"), "3-5: UAV id = 3: expected distinct ids (given twice)");
  const std::string range_ids = ": expected LOW-HIGH with ids from 0 to " + std::to_string(sim::kMaxUavCount - 1);
  EXPECT_EQ(error_of("1-"), "1-" + range_ids);
  EXPECT_EQ(error_of("-3"), "-3" + range_ids);
  EXPECT_EQ(error_of("0-1000"), "0-1000" + range_ids);
  EXPECT_EQ(error_of("1-2-3"), "1-2-3" + range_ids);
  const std::string one_id = ": expected an id from 0 to " + std::to_string(sim::kMaxUavCount - 1);
  for (const std::string bad : {"x", "1000", "1000000", " 1", "+1", "0x1"}) {
    EXPECT_EQ(error_of(bad).rfind(bad + one_id, 0), 0u) << bad << ": " << error_of(bad);
  }
  EXPECT_EQ(error_of("0,,1").rfind("\"\"" + one_id, 0), 0u) << error_of("0,,1");
  EXPECT_EQ(error_of(""), "\"\": expected ID[,ID...] with ids or ranges LOW-HIGH");
  EXPECT_EQ(error_of("0,1,"), "0,1,: expected ID[,ID...] with ids or ranges LOW-HIGH");
}

// The paper scenario with `uavs` UAVs.
sim::Model paper_model(int uavs) {
  nlohmann::json doc = sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json").source;
  doc["uav"]["count"] = uavs;
  return sim::make_model(sim::parse_config(doc));
}

// Plays one episode with decisions from `backend` (UAVs `ids`, one act_batch per step) and,
// for each UAV, from `per_uav` (one act() per UAV); returns the steps whose decisions differ
// in move or power, and the largest message difference in `message_diff`.
int play_both(const sim::Model& model, PolicyBackend& batched, PolicyBackend& per_uav, const std::vector<int>& ids,
              double& message_diff) {
  const uint64_t seed = 9, episode = 3;
  sim::BatchState state = sim::make_batch_state(model, 1);
  sim::BatchActions actions = sim::make_batch_actions(model, 1);
  sim::reset_env(model, state, 0, sim::episode_world_seed(seed, episode));
  batched.reset(ids, episode, seed);
  per_uav.reset(ids, episode, seed);
  const size_t per_rx = static_cast<size_t>(model.num_message_slots) * model.adapted_size;
  std::vector<float> obs, adapted;
  std::vector<UavDecision> together;
  UavDecision alone;
  int differ = 0;
  message_diff = 0;
  while (!state.done[0]) {
    obs.clear();
    adapted.clear();
    for (int m : ids) {
      obs.insert(obs.end(), &state.obs[m * model.obs_size], &state.obs[(m + 1) * model.obs_size]);
      adapted.insert(adapted.end(), &state.adapted[m * per_rx], &state.adapted[(m + 1) * per_rx]);
    }
    batched.act_batch(ids, obs, adapted, together);
    EXPECT_EQ(together.size(), ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
      const int m = ids[i];
      per_uav.act(m, std::span<const float>(&state.obs[m * model.obs_size], model.obs_size),
                  std::span<const float>(&state.adapted[m * per_rx], per_rx), alone);
      differ += together[i].move != alone.move || together[i].power != alone.power;
      EXPECT_EQ(together[i].message.size(), static_cast<size_t>(model.message_size));
      for (int k = 0; k < model.message_size; ++k) {
        message_diff = std::max(message_diff, static_cast<double>(std::abs(together[i].message[k] - alone.message[k])));
      }
      actions.move[m] = together[i].move;
      actions.power[m] = together[i].power;
      std::copy(together[i].message.begin(), together[i].message.end(),
                actions.message.begin() + static_cast<std::ptrdiff_t>(m) * model.message_size);
    }
    sim::step(model, state, actions);
  }
  return differ;
}

TEST(PolicyBackendBatchTest, ScriptedBatchDecidesAsOneCallPerUav) {
  const sim::Model model = paper_model(12);
  const std::vector<int> ids = {7, 0, 3, 11, 4};
  for (const std::string policy : {"random", "greedy", "lawnmower"}) {
    auto batched = make_policy_backend({policy, ""}, model);
    auto single = make_policy_backend({policy, ""}, model);
    double message_diff = 1;
    EXPECT_EQ(play_both(model, *batched, *single, ids, message_diff), 0) << policy;
    EXPECT_EQ(message_diff, 0.0) << policy;
  }
}

#ifdef ISAC_TEST_WITH_POLICY
// One UAV's controller as before the batch call: a policy::UavActor per UAV.
class PerUavActors : public PolicyBackend {
 public:
  PerUavActors(const std::string& checkpoint, const sim::Model& model)
      : policy_(policy::Policy::load(checkpoint)), model_(model) {}
  std::string name() const override { return "per-UAV actors"; }
  void reset(const std::vector<int>& ids, uint64_t episode, uint64_t seed) override {
    for (int id : ids) {
      auto& a = actors_[id];
      if (!a)
        a = std::make_unique<policy::UavActor>(policy_, model_.num_uavs, policy::PowerMode::kLearned,
                                               model_.num_message_slots);
      a->reset(seed, episode, id);
    }
  }
  void act(int id, std::span<const float> obs, std::span<const float> adapted, UavDecision& d) override {
    const policy::UavDecision p = actors_.at(id)->act(obs.data(), adapted.data());
    d.move = p.move;
    d.power = p.power;
    d.message = p.message;
  }

 private:
  policy::Policy policy_;
  const sim::Model& model_;
  std::map<int, std::unique_ptr<policy::UavActor>> actors_;
};

TEST(PolicyBackendBatchTest, LearnedBatchDecidesAsPerUavActors) {
  // The shipped checkpoint (trained at M = 5) at M = 5 and at M = 20, for a range of UAVs,
  // and with comm.max_received_messages (4 slots).
  const std::string checkpoint = std::string(ISAC_SOURCE_DIR) + "/models/paper.pt";
  std::vector<int> range(10);
  std::iota(range.begin(), range.end(), 5);
  struct Case {
    int uavs;
    std::vector<int> ids;
    int max_received;
  };
  for (const Case& c : {Case{5, {0, 1, 2, 3, 4}, 0}, Case{20, range, 0}, Case{20, range, 4}}) {
    nlohmann::json doc = sim::load_config(std::string(ISAC_CONFIG_DIR) + "/paper.json").source;
    doc["uav"]["count"] = c.uavs;
    if (c.max_received > 0) doc["comm"]["max_received_messages"] = c.max_received;
    const sim::Model model = sim::make_model(sim::parse_config(doc));
    auto batched = make_policy_backend({"", checkpoint}, model);
    PerUavActors single(checkpoint, model);
    double message_diff = 1;
    EXPECT_EQ(play_both(model, *batched, single, c.ids, message_diff), 0) << c.uavs << " UAVs";
    // Batch 1 is a matrix-vector product, the batch a matrix product: the last bits differ,
    // and the LSTM carries that over the episode (measured: at most 1.1e-4 after 100 steps).
    EXPECT_LT(message_diff, 1e-3) << c.uavs << " UAVs";
  }
}
#endif

}  // namespace
}  // namespace isac::uav
