// The twin's metrics are published once per step and serialized once per step for every
// reader: TwinApi::metrics_text() hands every reader between two published states the same
// text object (made by the first that reads it), a new one after each state and each
// recorded episode; its counters, last step and latency histogram are those of the states
// published (latencies of -1, a deadline passed, not counted), and its text is what
// metrics_text / metrics_json make of TwinApi::metrics().
#include <memory>

#include <gtest/gtest.h>

#include "services/api/metrics_format.hpp"
#include "services/api/run_history.hpp"
#include "services/twin/twin_api.hpp"

namespace {

using nlohmann::json;

// A state of step `step` with `steps` steps counted and latency `latency_ms`.
std::shared_ptr<const isac::msg::ScenarioState> state(uint32_t step, uint64_t steps, double latency_ms) {
  auto s = std::make_shared<isac::msg::ScenarioState>();
  s->step(step);
  s->metrics().step_latency_ms(latency_ms);
  s->metrics().episode_coverage(0.25 * step);
  s->metrics().transmitted(4);
  s->metrics().decoded(3);
  isac::msg::TwinCounters c;
  c.steps(steps);
  c.missed_actions(steps / 2);
  s->counters(c);
  return s;
}

TEST(TwinMetricsTest, TextIsMadeOncePerPublishedStepForEveryReader) {
  isac::api::MemoryRunHistory history;
  isac::twin::TwinApi api(history, "test");
  const auto before = api.metrics_text();
  EXPECT_EQ(api.metrics_text(), before) << "nothing published: the same text";
  EXPECT_EQ(api.metrics().steps, 0u);

  api.publish_state(state(1, 1, 0.4));
  const auto first = api.metrics_text();
  EXPECT_NE(first, before);
  // Readers between two steps share one text, made once.
  const std::string* made = &first->prometheus.text();
  for (int i = 0; i < 5; ++i) {
    const auto again = api.metrics_text();
    EXPECT_EQ(again, first);
    EXPECT_EQ(&again->prometheus.text(), made);
  }
  api.publish_state(state(2, 2, -1));  // the deadline passed: no latency
  api.publish_state(state(3, 3, 2.0));
  const auto third = api.metrics_text();
  EXPECT_NE(third, first);

  const isac::api::TwinMetrics m = api.metrics();
  EXPECT_EQ(m.steps, 3u);
  EXPECT_EQ(m.step_latency.count, 2u);
  EXPECT_DOUBLE_EQ(m.step_latency.sum_s, 0.0024);
  ASSERT_TRUE(m.last_step);
  EXPECT_DOUBLE_EQ(m.last_step->coverage, 0.75);
  EXPECT_DOUBLE_EQ(m.last_step->efficiency, 0.75);
  bool counted = false;
  for (const auto& c : m.counters) counted |= c.name == "missed_actions" && c.value == 1;
  EXPECT_TRUE(counted);
  // Buckets: 0.4 ms is below 0.5 ms; 2 ms below 2.5 ms.
  for (size_t i = 0; i < m.step_latency.upper_bounds_s.size(); ++i) {
    const double bound = m.step_latency.upper_bounds_s[i];
    const uint64_t expected = (bound > 0.0004 ? 1 : 0) + (bound > 0.002 ? 1 : 0);
    EXPECT_EQ(m.step_latency.cumulative[i], expected) << "le " << bound;
  }

  // The texts are the formats of those metrics.
  const isac::api::RequestCounts requests = {{{"/metrics", 200}, 7}};
  EXPECT_EQ(isac::api::metrics_text(*third, requests), isac::api::metrics_text(m, requests));
  EXPECT_EQ(json::parse(isac::api::metrics_json_text(*third, requests)), isac::api::metrics_json(m, requests));
  EXPECT_NE(third->prometheus.text().find("isac_twin_steps_total 3\n"), std::string::npos) << third->prometheus.text();

  // A reset state (step 0) has no last step; a recorded episode is published at once.
  api.publish_state(state(0, 3, -1));
  EXPECT_FALSE(api.metrics().last_step);
  const auto reset = api.metrics_text();
  isac::twin::FinishedEpisode e;
  e.run_id = 9;
  e.episode = 4;
  e.result.coverage = 0.5;
  api.record(e);
  EXPECT_NE(api.metrics_text(), reset);
  ASSERT_TRUE(api.metrics().last_episode);
  EXPECT_DOUBLE_EQ(api.metrics().last_episode->coverage, 0.5);
  EXPECT_EQ(json::parse(api.metrics_text()->json.text())["last_episode"]["episode"], 4);
}

}  // namespace
