// The store's evaluations (schema v3): a round trip of every field through a reopened database,
// the state machine of a training job (terminal states change no more, a queued one cannot
// finish), the JSON form, and the errors for an unknown one.
#include <gtest/gtest.h>

#include "services/store/store.hpp"
#include "tests/store/store_test_dir.hpp"

namespace isac::store {
namespace {

using nlohmann::json;
using test::TestDir;

TEST(StoreEvaluations, FollowTheJobStateMachineAndKeepEveryField) {
  TestDir dir;
  const json request = {{"policy", "lawnmower"}, {"episodes", 3}, {"seed", 11}, {"comm", "channel"}};
  const json config = {{"num_uavs", 5}, {"episode", {{"max_steps", 20}}}};
  int64_t id = 0, other = 0;
  {
    auto store = Store::open(dir.path());
    const Evaluation queued = store->create_evaluation({request, config});
    id = queued.id;
    EXPECT_EQ(queued.state, JobState::kQueued);
    EXPECT_FALSE(queued.created_at.empty());
    EXPECT_FALSE(queued.started_at);
    EXPECT_FALSE(queued.result);
    const Evaluation running = store->update_evaluation(id, {JobState::kRunning, 99, std::nullopt, std::nullopt});
    EXPECT_EQ(running.pid, 99);
    ASSERT_TRUE(running.started_at);
    EXPECT_FALSE(running.ended_at);
    const json result = {{"policy", "lawnmower"}, {"coverage_mean", 0.625}, {"episodes", 3}};
    const Evaluation finished = store->update_evaluation(id, {JobState::kFinished, std::nullopt, std::nullopt, result});
    EXPECT_TRUE(finished.ended_at);
    other = store->create_evaluation({request, config}).id;
  }
  auto store = Store::open(dir.path());
  const std::vector<Evaluation> all = store->list_evaluations();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, other);  // newest first
  const Evaluation& e = all[1];
  EXPECT_EQ(e.id, id);
  EXPECT_EQ(e.state, JobState::kFinished);
  EXPECT_EQ(e.request, request);
  EXPECT_EQ(e.config, config);
  EXPECT_EQ(e.pid, 99);
  EXPECT_EQ(e.result, (json{{"policy", "lawnmower"}, {"coverage_mean", 0.625}, {"episodes", 3}}));
  EXPECT_EQ(json(*store->get_evaluation(id)), json(e));
  Evaluation back;
  from_json(json(e), back);
  EXPECT_EQ(json(back), json(e));
  EXPECT_FALSE(store->get_evaluation(77));
  try {
    store->update_evaluation(id, {JobState::kRunning, std::nullopt, std::nullopt, std::nullopt});
    FAIL() << "a finished evaluation started again";
  } catch (const StoreConflict& error) {
    EXPECT_NE(
        std::string(error.what()).find("evaluation " + std::to_string(id) + " is finished: cannot become running"),
        std::string::npos)
        << error.what();
  }
  EXPECT_THROW(store->update_evaluation(other, {JobState::kFinished, std::nullopt, std::nullopt, std::nullopt}),
               StoreConflict);
  const Evaluation failed = store->update_evaluation(other, {JobState::kFailed, std::nullopt, "exit 2", std::nullopt});
  EXPECT_EQ(failed.error, "exit 2");
  EXPECT_FALSE(failed.result);
  EXPECT_THROW(store->update_evaluation(77, {JobState::kRunning, std::nullopt, std::nullopt, std::nullopt}),
               StoreNotFound);
}

}  // namespace
}  // namespace isac::store
