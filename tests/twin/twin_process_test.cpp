// The twin as processes on loopback: isac-twin with M isac-agent processes plays the same
// episodes as the in-process runner; agents killed mid-episode are hovered over and rejoin
// when restarted; a restarted twin is served again; bad input is rejected and counted; two
// domains do not see each other. Every test uses fresh random domain ids. No wall-clock
// time is asserted: deadlines here are generous and only bound how long a test can hang.
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "agents/scripted/swarm_runner.hpp"
#include "services/dds/wire.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin {
namespace {

using namespace std::chrono_literals;
using testing::in_process;
using testing::Process;
using testing::random_domain;
using testing::start_agent;
using testing::start_twin;
using testing::twin_counters;
using testing::twin_summary;

// Runs a twin (with `twin_flags` added) with agents serving `groups` (one process each) and
// returns its summary.
nlohmann::json run_over_dds(const std::string& config_path, const std::string& policy,
                            const std::vector<std::string>& groups, int episodes, uint64_t seed,
                            nlohmann::json* counters, const std::vector<std::string>& twin_flags = {}) {
  const std::string domain = std::to_string(random_domain());
  std::vector<std::unique_ptr<Process>> agents;
  for (const auto& g : groups) {
    agents.push_back(start_agent({"--policy", policy, "--uav", g, "--domain", domain, "--once"}));
  }
  std::vector<std::string> twin_args{
      "--config", config_path,          "--domain",      domain,  "--episodes",        std::to_string(episodes),
      "--seed",   std::to_string(seed), "--deadline-ms", "10000", "--join-timeout-ms", "60000"};
  twin_args.insert(twin_args.end(), twin_flags.begin(), twin_flags.end());
  auto twin = start_twin(twin_args);
  const int rc = twin->wait(150s);
  EXPECT_EQ(rc, 0) << twin->err();
  for (auto& a : agents) {
    EXPECT_EQ(a->wait(20s), 0) << a->err();
  }
  if (counters) *counters = twin_counters(twin->err());
  return twin_summary(twin->out());
}

TEST(TwinEquivalenceTest, GreedyOverDdsEqualsInProcess) {
  const std::string config = testing::paper_config_path();
  nlohmann::json counters;
  const auto dds = run_over_dds(config, "greedy", {"0,1,2", "3,4"}, 2, 7, &counters);
  const auto ref = in_process(config, "greedy", 2, 7);
  ASSERT_TRUE(dds.is_object()) << dds;
  EXPECT_EQ(dds, ref) << "over DDS:   " << dds.dump() << "\nin process: " << ref.dump();
  ASSERT_TRUE(counters.is_object());
  EXPECT_EQ(counters["missed_actions"], 0);
  EXPECT_EQ(counters["rejected_actions"], 0);
  EXPECT_EQ(counters["accepted_actions"], 2 * 100 * 5);
}

TEST(TwinEquivalenceTest, RandomOverDdsEqualsInProcessWithOneProcessPerUav) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 40}}}});
  nlohmann::json counters;
  const auto dds = run_over_dds(config, "random", {"0", "1", "2", "3", "4"}, 2, 11, &counters);
  const auto ref = in_process(config, "random", 2, 11);
  ASSERT_TRUE(dds.is_object()) << dds;
  EXPECT_EQ(dds, ref) << "over DDS:   " << dds.dump() << "\nin process: " << ref.dump();
  // The random swarm transmits, so this also checks the relay: decoded/detected/lost counts agree.
  EXPECT_GT(ref["per_episode"][0]["transmitted"].get<long>(), 0);
  EXPECT_EQ(counters["missed_actions"], 0);
}

TEST(TwinEquivalenceTest, LawnmowerWithAReorderedUavSplitEqualsInProcess) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  const auto dds = run_over_dds(config, "lawnmower", {"4,0", "2,3,1"}, 1, 3, nullptr);
  EXPECT_EQ(dds, in_process(config, "lawnmower", 1, 3));
}

TEST(TwinEquivalenceTest, MovingTargetsOverDdsEqualInProcess) {
  // config/moving.json's targets: the twin moves them as isac eval does, and its summary
  // carries the instantaneous coverage (mean, spread, standard error) beside coverage.
  const std::string config = testing::write_config(
      {{"episode", {{"max_steps", 40}}},
       {"targets", {{"motion", "random_waypoint"}, {"speed_mps", {5, 15}}, {"pause_s", {0, 10}}}}});
  const auto dds = run_over_dds(config, "greedy", {"0,1,2", "3,4"}, 2, 13, nullptr);
  const auto ref = in_process(config, "greedy", 2, 13);
  ASSERT_TRUE(dds.is_object()) << dds;
  EXPECT_EQ(dds, ref) << "over DDS:   " << dds.dump() << "\nin process: " << ref.dump();
  for (const char* key :
       {"instant_coverage_mean", "instant_coverage_std", "instant_coverage_stderr", "coverage_stderr"}) {
    EXPECT_TRUE(dds.contains(key)) << key;
  }
  EXPECT_GT(dds["instant_coverage_mean"].get<double>(), 0);
  // The targets moved: the same seeds with static targets give other episodes.
  const std::string still = testing::write_config({{"episode", {{"max_steps", 40}}}});
  EXPECT_NE(in_process(still, "greedy", 2, 13)["per_episode"], ref["per_episode"]);
}

TEST(TwinEquivalenceTest, SameEpisodesWithTheXmlProfilesLoaded) {
  // Twin and agents read config/qos/isac.xml (FASTRTPS_DEFAULT_PROFILES_FILE) instead of the code defaults.
  const std::string profiles = std::string(ISAC_CONFIG_DIR) + "/qos/isac.xml";
  setenv("FASTRTPS_DEFAULT_PROFILES_FILE", profiles.c_str(), 1);
  const std::string config = testing::write_config({{"episode", {{"max_steps", 30}}}});
  nlohmann::json counters;
  const auto dds = run_over_dds(config, "greedy", {"0,1", "2,3,4"}, 1, 21, &counters);
  unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  EXPECT_EQ(dds, in_process(config, "greedy", 1, 21));
  EXPECT_EQ(counters["incompatible_qos"], 0);
}

TEST(TwinEquivalenceTest, UavRangesWithTheStrongestMessagesOnlyEqualInProcess) {
  // Agents given ranges and mixes (--uav 0-4, 5,6-7), each answering its UAVs once per step,
  // and comm.max_received_messages = 3: observations carry the 3 strongest messages, as in process.
  const std::string config = testing::write_config(
      {{"uav", {{"count", 8}}}, {"episode", {{"max_steps", 30}}}, {"comm", {{"max_received_messages", 3}}}});
  nlohmann::json counters;
  const auto dds = run_over_dds(config, "random", {"0-4", "5,6-7"}, 2, 17, &counters);
  const auto ref = in_process(config, "random", 2, 17);
  ASSERT_TRUE(dds.is_object()) << dds;
  EXPECT_EQ(dds, ref) << "over DDS:   " << dds.dump() << "\nin process: " << ref.dump();
  EXPECT_GT(ref["per_episode"][0]["transmitted"].get<long>(), 0);
  EXPECT_EQ(counters["missed_actions"], 0);
  EXPECT_EQ(counters["accepted_actions"], 2 * 30 * 8);
}

TEST(TwinEquivalenceTest, BatchedSamplesEqualInProcess) {
  // isac-twin --batched: one observation sample per step for every UAV, one answer sample per
  // agent and step; agents follow on their own. All M - 1 messages, then the 3 strongest.
  for (const nlohmann::json& comm : {nlohmann::json::object(), nlohmann::json{{"max_received_messages", 3}}}) {
    const std::string config =
        testing::write_config({{"uav", {{"count", 8}}}, {"episode", {{"max_steps", 30}}}, {"comm", comm}});
    nlohmann::json counters;
    const auto dds = run_over_dds(config, "random", {"0-4", "5,6-7"}, 2, 17, &counters, {"--batched"});
    const auto ref = in_process(config, "random", 2, 17);
    ASSERT_TRUE(dds.is_object()) << dds;
    EXPECT_EQ(dds, ref) << comm << "\nover DDS:   " << dds.dump() << "\nin process: " << ref.dump();
    EXPECT_GT(ref["per_episode"][0]["transmitted"].get<long>(), 0);
    // Every UAV's action and message of every step, unpacked from the agents' batches.
    EXPECT_EQ(counters["missed_actions"], 0) << comm;
    EXPECT_EQ(counters["accepted_actions"], 2 * 30 * 8) << comm;
    EXPECT_EQ(counters["accepted_messages"], 2 * 30 * 8) << comm;
    EXPECT_EQ(counters["rejected_actions"], 0) << comm;
  }
}

#ifdef ISAC_TEST_WITH_POLICY
// `checkpoint` served by two agent processes (UAVs 0-2 and 3-4) to a twin with `twin_flags`
// plays the episodes `isac eval` plays (paper scenario, 2 episodes, run seed `seed`).
void expect_checkpoint_over_dds_equals_eval(const std::string& checkpoint, uint64_t seed,
                                            const std::vector<std::string>& twin_flags) {
  const std::string config = testing::paper_config_path();
  Process eval(
      ISAC_CLI_EXE,
      {"eval", "--policy", checkpoint, "--config", config, "--episodes", "2", "--seed", std::to_string(seed), "--json"},
      "eval");
  ASSERT_EQ(eval.wait(300s), 0) << eval.err();
  const auto ref = nlohmann::json::parse(eval.out());
  const std::string domain = std::to_string(random_domain());
  auto a = start_agent({"--checkpoint", checkpoint, "--uav", "0,1,2", "--domain", domain, "--once"});
  auto b = start_agent({"--checkpoint", checkpoint, "--uav", "3,4", "--domain", domain, "--once"});
  std::vector<std::string> twin_args{
      "--config",      config,  "--domain",          domain, "--episodes", "2", "--seed", std::to_string(seed),
      "--deadline-ms", "10000", "--join-timeout-ms", "60000"};
  twin_args.insert(twin_args.end(), twin_flags.begin(), twin_flags.end());
  auto twin = start_twin(twin_args);
  ASSERT_EQ(twin->wait(150s), 0) << twin->err();
  EXPECT_EQ(a->wait(20s), 0) << a->err();
  EXPECT_EQ(b->wait(20s), 0) << b->err();
  const auto dds = twin_summary(twin->out());
  ASSERT_TRUE(dds.is_object()) << twin->out();
  for (const char* key :
       {"episodes", "coverage_mean", "coverage_std", "discounted_reward_mean", "efficiency_mean", "per_episode"}) {
    EXPECT_EQ(dds[key], ref[key]) << key << "\nover DDS:   " << dds.dump() << "\nin process: " << ref.dump();
  }
}

TEST(TwinEquivalenceTest, BatchedSamplesWithTheShippedCheckpointEqualIsacEval) {
  // The learned swarm (models/paper.pt) over batched samples.
  expect_checkpoint_over_dds_equals_eval(std::string(ISAC_SOURCE_DIR) + "/models/paper.pt", 13, {"--batched"});
}

TEST(TwinEquivalenceTest, CheckpointPolicyOverDdsEqualsIsacEval) {
  // A (briefly) trained checkpoint, served by two agent processes, against `isac eval`.
  const std::string run_dir = testing::temp_path("ckpt_run");
  Process train(ISAC_CLI_EXE,
                {"train", "--config", testing::paper_config_path(), "--out", run_dir, "--epochs", "1", "--seed", "3"},
                "train");
  ASSERT_EQ(train.wait(300s), 0) << train.err();
  expect_checkpoint_over_dds_equals_eval(run_dir + "/checkpoint.pt", 11, {});
}

TEST(TwinEquivalenceTest, MappoCheckpointOverDdsEqualsIsacEval) {
  // A MAPPO run's checkpoint is the actor alone (its critic lies beside it, never sent to an
  // agent): the agents fly it as any other, with the episodes of `isac eval`.
  const std::string run_dir = testing::temp_path("mappo_run");
  const std::string config = testing::write_config({{"train",
                                                     {{"algorithm", "mappo"},
                                                      {"batch_episodes", 5},
                                                      {"episodes_per_epoch", 5},
                                                      {"ppo_epochs", 2},
                                                      {"optimizer", nullptr},
                                                      {"learning_rate", nullptr},
                                                      {"value_coef", nullptr},
                                                      {"entropy_coef", nullptr},
                                                      {"grad_clip_norm", nullptr}}},
                                                    {"policy", {{"uav_index", true}, {"step_fraction", true}}}});
  Process train(ISAC_CLI_EXE, {"train", "--config", config, "--out", run_dir, "--epochs", "1", "--seed", "3"}, "train");
  ASSERT_EQ(train.wait(300s), 0) << train.err();
  ASSERT_TRUE(std::filesystem::exists(run_dir + "/checkpoint.pt.mappo-1")) << "the critic's state beside it";
  expect_checkpoint_over_dds_equals_eval(run_dir + "/checkpoint.pt", 11, {});
}

TEST(TwinEquivalenceTest, OneAgentServingEveryUavWithTheShippedCheckpointEqualsIsacEval) {
  // One process for all UAVs (--uav 0-4): one batched forward per step. Also with
  // comm.max_received_messages = 2 (the network takes any slot count), and with
  // deterministic actions (--actions argmax on both sides).
  // And the imitation swarms, whose inputs include each UAV's step fraction and index (the
  // moving one on moving targets), and the MAPPO swarm (its critic stays out of the checkpoint).
  const std::string paper = std::string(ISAC_SOURCE_DIR) + "/models/paper.pt";
  const std::string imitation = std::string(ISAC_SOURCE_DIR) + "/models/paper_imitation.pt";
  const std::string moving = std::string(ISAC_SOURCE_DIR) + "/models/moving_imitation.pt";
  const std::string mappo = std::string(ISAC_SOURCE_DIR) + "/models/mappo.pt";
  const std::vector<std::array<std::string, 3>> cases{
      {paper, testing::paper_config_path(), "sampled"},
      {paper, testing::write_config({{"comm", {{"max_received_messages", 2}}}}), "sampled"},
      {paper, testing::paper_config_path(), "argmax"},
      {imitation, testing::paper_config_path(), "sampled"},
      {moving, std::string(ISAC_CONFIG_DIR) + "/moving.json", "sampled"},
      {mappo, std::string(ISAC_CONFIG_DIR) + "/mappo.json", "sampled"}};
  for (const auto& [checkpoint, config, actions] : cases) {
    Process eval(ISAC_CLI_EXE,
                 {"eval", "--policy", checkpoint, "--config", config, "--episodes", "2", "--seed", "13", "--actions",
                  actions, "--json"},
                 "eval");
    ASSERT_EQ(eval.wait(300s), 0) << eval.err();
    const auto ref = nlohmann::json::parse(eval.out());
    const std::string domain = std::to_string(random_domain());
    auto agent =
        start_agent({"--checkpoint", checkpoint, "--uav", "0-4", "--domain", domain, "--once", "--actions", actions});
    auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "2", "--seed", "13", "--deadline-ms",
                            "10000", "--join-timeout-ms", "60000"});
    ASSERT_EQ(twin->wait(150s), 0) << twin->err();
    EXPECT_EQ(agent->wait(20s), 0) << agent->err();
    // One decision batch per step: 2 episodes of 100 steps.
    EXPECT_NE(agent->err().find("; 200 decision batch(es)"), std::string::npos) << agent->err();
    const auto dds = twin_summary(twin->out());
    ASSERT_TRUE(dds.is_object()) << twin->out();
    for (const char* key :
         {"episodes", "coverage_mean", "coverage_std", "discounted_reward_mean", "efficiency_mean", "per_episode"}) {
      EXPECT_EQ(dds[key], ref[key]) << checkpoint << ", " << config << ", " << actions << ": " << key
                                    << "\nover DDS:   " << dds.dump() << "\nin process: " << ref.dump();
    }
  }
}
#endif

// A killed agent's UAVs hover; the restarted agent rejoins (per-UAV or --batched samples).
void kill_and_restart_an_agent(const std::vector<std::string>& twin_flags) {
  // Real time, 50 ms per step: long enough to kill and restart an agent mid-episode.
  const std::string config = testing::write_config({{"episode", {{"max_steps", 80}, {"step_s", 0.05}}}});
  const int domain_id = random_domain();
  const std::string domain = std::to_string(domain_id);
  testing::StateProbe probe(domain_id);
  auto a = start_agent({"--policy", "greedy", "--uav", "0,1,2", "--domain", domain});
  auto b = start_agent({"--policy", "greedy", "--uav", "3,4", "--domain", domain});
  std::vector<std::string> twin_args{"--config", config,       "--domain",      domain, "--episodes",
                                     "2",        "--realtime", "--deadline-ms", "40",   "--join-timeout-ms",
                                     "60000"};
  twin_args.insert(twin_args.end(), twin_flags.begin(), twin_flags.end());
  auto twin = start_twin(twin_args);
  auto answered = [](const isac::msg::ScenarioState& s, int uav) { return s.uavs()[uav].agent_answered(); };
  ASSERT_TRUE(probe.wait_for([&](const auto& s) { return s.step() >= 5 && answered(s, 3) && answered(s, 4); }, 60s))
      << twin->err();
  b->kill(SIGKILL);
  b->wait(10s);
  uint32_t killed_at_episode = 0;
  ASSERT_TRUE(probe.wait_for(
      [&](const auto& s) {
        killed_at_episode = s.episode();
        return s.step() > 0 && !answered(s, 3) && !answered(s, 4) && answered(s, 0);
      },
      30s))
      << twin->err();
  EXPECT_EQ(killed_at_episode, 0u) << "the kill should land in the first episode";
  auto b2 = start_agent({"--policy", "greedy", "--uav", "3,4", "--domain", domain});
  EXPECT_TRUE(probe.wait_for([&](const auto& s) { return s.step() > 0 && answered(s, 3) && answered(s, 4); }, 60s))
      << "the restarted agent did not rejoin\n"
      << twin->err() << b2->err();
  ASSERT_EQ(twin->wait(120s), 0) << twin->err();
  const auto summary = twin_summary(twin->out());
  ASSERT_TRUE(summary.is_object()) << twin->out();
  ASSERT_EQ(summary["episodes"], 2);
  for (const auto& e : summary["per_episode"]) EXPECT_EQ(e["steps"], 80);
  const auto counters = twin_counters(twin->err());
  EXPECT_GT(counters["missed_actions"].get<long>(), 0);
  EXPECT_EQ(counters["rejected_actions"], 0);
  a->kill(SIGTERM);
  b2->kill(SIGTERM);
  EXPECT_EQ(a->wait(20s), 0) << a->err();
  EXPECT_EQ(b2->wait(20s), 0) << b2->err();
}

TEST(TwinFaultTest, KilledAgentIsHoveredOverAndRejoinsWhenRestarted) { kill_and_restart_an_agent({}); }

TEST(TwinFaultTest, KilledAgentOfABatchedTwinIsHoveredOverAndRejoinsWhenRestarted) {
  kill_and_restart_an_agent({"--batched"});
}

// Kill the twin (twice): the agent keeps running and serves the next twin. (Its fresh-clone
// hangs of 2026-12-13 were domain collisions with runs beside it: in one the agent served a
// run id that the test's twin never had. Domains are now reserved per process.)
TEST(TwinFaultTest, AgentsServeARestartedTwinAsANewRun) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 50}, {"step_s", 0.05}}}});
  const int domain_id = random_domain();
  const std::string domain = std::to_string(domain_id);
  testing::StateProbe probe(domain_id);
  auto agent = start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", domain});
  // Two twins killed while stepping as fast as the agent answers (samples in flight both
  // ways: this is what broke Fast DDS's shared-memory ports, which the programs no longer
  // use; the agent keeps its one participant throughout), the first in real time, the
  // second flat out.
  uint64_t previous_run = 0;
  for (const bool realtime : {true, false}) {
    std::vector<std::string> args = {"--config", config, "--domain", domain, "--episodes", "50", "--seed", "5"};
    if (realtime) args.push_back("--realtime");
    auto doomed = start_twin(args);
    ASSERT_TRUE(probe.wait_for(
        [&](const auto& s) {
          if (s.run_id() == previous_run || s.step() < 5) return false;
          previous_run = s.run_id();
          return true;
        },
        60s))
        << doomed->err() << agent->err();
    doomed->kill(SIGKILL);
    doomed->wait(10s);
  }
  auto last = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--seed", "9", "--deadline-ms",
                          "10000", "--join-timeout-ms", "60000"});
  ASSERT_EQ(last->wait(120s), 0) << last->err() << "\nagent:\n" << agent->err();
  // The agent reset its controllers for the new run: the episode is the in-process one.
  EXPECT_EQ(twin_summary(last->out()), in_process(config, "greedy", 1, 9)) << agent->err();
  EXPECT_EQ(twin_counters(last->err())["missed_actions"], 0) << last->err();
  agent->kill(SIGINT);
  EXPECT_EQ(agent->wait(20s), 0) << agent->err();
  EXPECT_NE(agent->err().find("3 run(s)"), std::string::npos) << agent->err();
}

// Waits until the twin has rejected `actions` actions and `messages` messages, lets its one
// episode end, and checks its exit counters: those counts, one stale action, none accepted.
void expect_rejections(testing::StateProbe& probe, Process& twin, long actions, long messages) {
  ASSERT_TRUE(probe.wait_for(
      [&](const auto& s) {
        return static_cast<long>(s.counters().rejected_actions()) >= actions &&
               static_cast<long>(s.counters().rejected_messages()) >= messages;
      },
      30s))
      << twin.err();
  ASSERT_EQ(twin.wait(60s), 0) << twin.err();
  const auto counters = twin_counters(twin.err());
  EXPECT_EQ(counters["rejected_actions"], actions) << twin.err();
  EXPECT_EQ(counters["rejected_messages"], messages) << twin.err();
  EXPECT_EQ(counters["stale_actions"], 1) << twin.err();
  EXPECT_EQ(counters["accepted_actions"], 0);
}

TEST(TwinInputTest, BadActionsAndMessagesAreRejectedAndCounted) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 60}, {"step_s", 0.05}}}});
  const int domain_id = random_domain();
  testing::StateProbe probe(domain_id);
  auto twin = start_twin({"--config", config, "--domain", std::to_string(domain_id), "--episodes", "1", "--realtime",
                          "--deadline-ms", "20", "--join-timeout-ms", "0"});
  testing::AnswerPublisher bad(domain_id);
  ASSERT_TRUE(bad.wait_matched(30s)) << twin->err();
  ASSERT_TRUE(probe.wait_for([](const auto& s) { return s.step() >= 1; }, 30s)) << twin->err();
  // One sample per instance (the topics are KEEP_LAST 1 per UAV), each malformed one way.
  bad.action(99, 0, 0);        // unknown UAV
  bad.action(0, 12, 0);        // move out of range
  bad.action(1, 0, 7);         // power out of range
  bad.action(2, 0, -2);        // power below silent
  bad.action(3, 0, 0, 12345);  // well formed, another run: stale, not rejected
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::vector<float> with_nan(24, 0.0f), with_inf(24, 0.0f);
  with_nan[5] = nan;
  with_inf[0] = inf;
  bad.message(0, with_nan);                    // NaN
  bad.message(1, with_inf);                    // infinite
  bad.message(2, std::vector<float>(5, 0));    // wrong length
  bad.message(-7, std::vector<float>(24, 0));  // unknown sender
  bad.flush();
  expect_rejections(probe, *twin, 4, 4);
  EXPECT_NE(twin->err().find("uav_id = 99: expected 0.."), std::string::npos) << twin->err();
  EXPECT_NE(twin->err().find(": expected a finite number"), std::string::npos) << twin->err();
  EXPECT_EQ(twin_summary(twin->out())["episodes"], 1);
}

TEST(TwinInputTest, BadAnswerBatchesAreRejectedAndTheirEntriesCheckedOneByOne) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 60}, {"step_s", 0.05}}}});
  const int domain_id = random_domain();
  testing::StateProbe probe(domain_id);
  auto twin = start_twin({"--config", config, "--domain", std::to_string(domain_id), "--episodes", "1", "--realtime",
                          "--deadline-ms", "20", "--join-timeout-ms", "0", "--batched"});
  testing::AnswerPublisher bad(domain_id);
  ASSERT_TRUE(bad.wait_batch_matched(30s)) << twin->err();
  ASSERT_TRUE(probe.wait_for([](const auto& s) { return s.step() >= 1; }, 30s)) << twin->err();
  // A batch whose entries have different lengths: one rejected action.
  isac::msg::AnswerBatch uneven;
  uneven.agent_key(1);
  uneven.uav_ids({0, 1});
  uneven.moves({0});
  uneven.power_indices({0, 0});
  uneven.messages(std::vector<float>(48, 0.0f));
  bad.batch(uneven);
  // A well-formed batch of run 0 (stale for the twin) whose entries are checked as the per-UAV
  // samples: UAV 99 (action and message rejected), UAV 0 with a NaN message (message rejected,
  // action stale).
  isac::msg::AnswerBatch entries;
  entries.agent_key(2);
  std::vector<float> zeros(24, 0.0f), with_nan(24, 0.0f);
  with_nan[3] = std::numeric_limits<float>::quiet_NaN();
  dds::add_answer(99, 0, 0, zeros, entries);
  dds::add_answer(0, 0, 0, with_nan, entries);
  bad.batch(entries);
  bad.flush();
  expect_rejections(probe, *twin, 2, 2);
  EXPECT_NE(
      twin->err().find("rejected answer batch: moves size = 1, power_indices size = 2: expected 2 (uav_ids size)"),
      std::string::npos)
      << twin->err();
  EXPECT_NE(twin->err().find("uav_id = 99: expected 0.."), std::string::npos) << twin->err();
  EXPECT_EQ(twin_summary(twin->out())["episodes"], 1);
}

TEST(TwinDomainTest, TwoDomainsDoNotSeeEachOther) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 20}}}});
  const auto [d1, d2] = testing::two_random_domains();
  auto agent = start_agent({"--policy", "greedy", "--uav", "0,1,2,3,4", "--domain", std::to_string(d1), "--once"});
  auto served = start_twin({"--config", config, "--domain", std::to_string(d1), "--episodes", "1", "--deadline-ms",
                            "10000", "--join-timeout-ms", "60000"});
  auto alone = start_twin({"--config", config, "--domain", std::to_string(d2), "--episodes", "1", "--deadline-ms", "20",
                           "--join-timeout-ms", "2000"});
  ASSERT_EQ(served->wait(120s), 0) << served->err();
  ASSERT_EQ(alone->wait(120s), 0) << alone->err();
  const auto c1 = twin_counters(served->err()), c2 = twin_counters(alone->err());
  EXPECT_EQ(c1["accepted_actions"], 20 * 5);
  EXPECT_EQ(c1["missed_actions"], 0);
  EXPECT_EQ(c2["accepted_actions"], 0);
  EXPECT_EQ(c2["stale_actions"], 0);
  EXPECT_EQ(c2["missed_actions"], 20 * 5);
  EXPECT_EQ(agent->wait(20s), 0) << agent->err();
  EXPECT_NE(agent->err().find("1 run(s)"), std::string::npos) << agent->err();
}

// Parses the JSON lines a monitor printed.
std::vector<nlohmann::json> json_lines(const std::string& text) {
  std::vector<nlohmann::json> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) lines.push_back(nlohmann::json::parse(line));
  }
  return lines;
}

TEST(TwinMonitorTest, PrintsTheStateAsJsonLinesFilteredByUavAndField) {
  const std::string config = testing::write_config({{"episode", {{"max_steps", 100}, {"step_s", 0.05}}}});
  const std::string domain = std::to_string(random_domain());
  auto agent = start_agent({"--policy", "random", "--uav", "0,1,2,3,4", "--domain", domain});
  auto twin = start_twin({"--config", config, "--domain", domain, "--episodes", "1", "--realtime"});
  Process by_field(ISAC_CLI_EXE, {"monitor", "--domain", domain, "--count", "3", "--field", "metrics.episode_coverage"},
                   "monitor");
  ASSERT_EQ(by_field.wait(60s), 0) << by_field.err();
  const auto lines = json_lines(by_field.out());
  ASSERT_EQ(lines.size(), 3u) << by_field.out();
  for (const auto& l : lines) {
    EXPECT_TRUE(l["metrics.episode_coverage"].is_number()) << l;
    EXPECT_TRUE(l.contains("step") && l.contains("episode") && l.contains("run_id")) << l;
  }
  Process by_uav(ISAC_CLI_EXE, {"monitor", "--domain", domain, "--count", "2", "--uav", "2", "--events"}, "monitor");
  ASSERT_EQ(by_uav.wait(60s), 0) << by_uav.err();
  int states = 0;
  for (const auto& l : json_lines(by_uav.out())) {
    if (l.contains("event")) {
      EXPECT_TRUE(l["event"]["kind"].is_string()) << l;
      continue;
    }
    ++states;
    ASSERT_EQ(l["uavs"].size(), 1u) << l;
    EXPECT_EQ(l["uavs"][0]["id"], 2);
    EXPECT_EQ(l["targets"].size(), 100u);
    for (const auto& link : l["links"]) EXPECT_TRUE(link["tx"] == 2 || link["rx"] == 2) << link;
  }
  EXPECT_GE(states, 1) << by_uav.out();
  twin->kill(SIGINT);
  EXPECT_EQ(twin->wait(30s), 0) << twin->err();
  agent->kill(SIGTERM);
  EXPECT_EQ(agent->wait(30s), 0) << agent->err();
}

TEST(TwinCliTest, SigtermStopsAnEndlessTwinCleanly) {
  const std::string domain = std::to_string(random_domain());
  auto twin = start_twin({"--domain", domain, "--deadline-ms", "20", "--join-timeout-ms", "0"});
  std::this_thread::sleep_for(300ms);
  twin->kill(SIGTERM);
  EXPECT_EQ(twin->wait(30s), 0) << twin->err();
  EXPECT_NE(twin->err().find("counters {"), std::string::npos) << twin->err();
  EXPECT_NE(twin->err().find("stopped by signal"), std::string::npos) << twin->err();
}

TEST(TwinCliTest, SilentUavsGetTheirObservationAgainWhileTheStepWaits) {
  // No agent at all: every step waits out its deadline. With --resend-ms each silent UAV's
  // observation is written again during the wait (at least once per step, the exact count
  // depends on timing); with 0 never. Both runs are otherwise identical.
  const std::string config = testing::write_config({{"episode", {{"max_steps", 2}}}});
  for (const char* resend : {"100", "0"}) {
    auto twin = start_twin({"--config", config, "--domain", std::to_string(random_domain()), "--episodes", "1",
                            "--deadline-ms", "500", "--join-timeout-ms", "0", "--resend-ms", resend});
    ASSERT_EQ(twin->wait(60s), 0) << twin->err();
    const auto counters = twin_counters(twin->err());
    ASSERT_TRUE(counters.is_object()) << twin->err();
    EXPECT_EQ(counters["missed_actions"], 2 * 5) << twin->err();
    if (std::string(resend) == "0") {
      EXPECT_EQ(counters["resent_observations"], 0) << twin->err();
    } else {
      EXPECT_GE(counters["resent_observations"].get<long>(), 2 * 5) << twin->err();
    }
  }
  auto bad = start_twin({"--resend-ms", "-1"});
  EXPECT_EQ(bad->wait(30s), 2) << bad->err();
}

TEST(TwinCliTest, BadUsageExitsTwo) {
  auto twin = start_twin({"--domain", "999"});
  EXPECT_EQ(twin->wait(30s), 2) << twin->err();
  auto agent = start_agent({"--policy", "nope", "--uav", "0"});
  EXPECT_EQ(agent->wait(30s), 2) << agent->err();
  auto no_uav = start_agent({"--policy", "greedy", "--uav", "1,1"});
  EXPECT_EQ(no_uav->wait(30s), 2) << no_uav->err();
  EXPECT_NE(no_uav->err().find("--uav 1: UAV id = 1: expected distinct ids"), std::string::npos) << no_uav->err();
  auto reversed = start_agent({"--policy", "greedy", "--uav", "0-3,5-2"});
  EXPECT_EQ(reversed->wait(30s), 2) << reversed->err();
  EXPECT_NE(reversed->err().find("--uav 5-2: expected LOW-HIGH with LOW <= HIGH"), std::string::npos)
      << reversed->err();
  auto checkpoint = start_agent({"--checkpoint", "model.pt", "--uav", "0", "--domain", "3"});
  EXPECT_EQ(checkpoint->wait(30s), 1) << checkpoint->err();
  // Without the policy library the agent says so; with it, the unreadable file is named.
  const std::string err = checkpoint->err();
  EXPECT_TRUE(err.find("policy library") != std::string::npos ||
              err.find("--checkpoint = model.pt") != std::string::npos)
      << err;
}

}  // namespace
}  // namespace isac::twin
