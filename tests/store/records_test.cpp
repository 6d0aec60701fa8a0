// The records' JSON form: every field survives to_json -> from_json, uint64 ids and seeds are
// exact decimal strings, job state names round trip and unknown ones are refused.
#include "services/store/records.hpp"

#include <limits>

#include <gtest/gtest.h>

namespace isac::store {
namespace {

using nlohmann::json;

TEST(StoreRecords, RunJsonRoundTripKeepsUint64IdsExact) {
  store::Run r{std::numeric_limits<uint64_t>::max(), (uint64_t{1} << 63) + 5, "label", json{{"a", 1}}, "t0", "t1", 3};
  json j = r;
  EXPECT_EQ(j["id"], "18446744073709551615");
  EXPECT_EQ(j["seed"], "9223372036854775813");
  store::Run back = j.get<store::Run>();
  EXPECT_EQ(back.id, r.id);
  EXPECT_EQ(back.seed, r.seed);
  EXPECT_EQ(back.label, r.label);
  EXPECT_EQ(back.config, r.config);
  EXPECT_EQ(back.ended_at, r.ended_at);
  EXPECT_EQ(back.episodes, 3);
  // A number is accepted too; text that is not a decimal uint64 is refused naming the field.
  j["id"] = 42u;
  EXPECT_EQ(j.get<store::Run>().id, 42u);
  j["id"] = "-1";
  EXPECT_THROW(j.get<store::Run>(), std::invalid_argument);
  j["id"] = "18446744073709551616";
  EXPECT_THROW(j.get<store::Run>(), std::invalid_argument);
}

TEST(StoreRecords, EpisodeJsonRoundTripKeepsEveryResultField) {
  Episode e;
  e.run_id = 7;
  e.episode = 2;
  e.seed = 99;
  e.result = sim::EpisodeResult{0.5, 0.25, -1.5, -2.5, -30.25, 0.75, 11, 7, 2, 2, 40};
  e.missed_actions = 4;
  e.finished_at = "t";
  Episode back = json(e).get<Episode>();
  EXPECT_EQ(json(back), json(e));
  EXPECT_EQ(back.result.total_reward_db_sum, -30.25);
  EXPECT_EQ(back.result.lost, 2);
  EXPECT_EQ(back.result.steps, 40);
}

TEST(StoreRecords, JobCurveAndChangeJsonRoundTrip) {
  TrainingJob t;
  t.id = 3;
  t.state = JobState::kFailed;
  t.config_overrides = json{{"lr", 0.001}};
  t.epochs = 5;
  t.seed = std::numeric_limits<uint64_t>::max();
  t.out_dir = "runs/job3";
  t.pid = 1234;
  t.created_at = "c";
  t.started_at = "s";
  t.error = "boom";
  json j = t;
  EXPECT_EQ(j["state"], "failed");
  EXPECT_TRUE(j["ended_at"].is_null());
  EXPECT_EQ(json(j.get<TrainingJob>()), j);

  TrainingCurvePoint p{3, 2, 0.5, -1.25, 0.75, json{{"total_loss", 1.5}}};
  EXPECT_EQ(json(json(p).get<TrainingCurvePoint>()), json(p));

  ScenarioChange c{4, "at", json{{"num_uavs", 3}}, "api"};
  EXPECT_EQ(json(json(c).get<ScenarioChange>()), json(c));
}

TEST(StoreRecords, JobStateNamesRoundTripAndUnknownIsRefused) {
  for (JobState s :
       {JobState::kQueued, JobState::kRunning, JobState::kFinished, JobState::kFailed, JobState::kCancelled}) {
    EXPECT_EQ(job_state_from_name(job_state_name(s)), s);
  }
  EXPECT_FALSE(job_state_is_terminal(JobState::kRunning));
  EXPECT_TRUE(job_state_is_terminal(JobState::kCancelled));
  try {
    job_state_from_name("done");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "job state = done: expected queued, running, finished, failed or cancelled");
  }
}

}  // namespace
}  // namespace isac::store
