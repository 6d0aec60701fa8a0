// TwinControl: the small interface between the HTTP API and the twin ("commands in, published
// snapshots out"). The API never touches the stepping loop: it reads what the twin last
// published (status, state, metrics, scenario) and hands commands to a queue that the loop
// drains between steps, so no HTTP client can make a step wait. The twin implements it
// (services/twin); the API's tests implement a fake.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/api/event_hub.hpp"
#include "services/api/run_history.hpp"

namespace isac::api {

// Where the lockstep loop is.
enum class Mode { kRunning, kPaused, kStopped };

// Name of a mode as the API writes it ("running", "paused", "stopped").
const char* mode_name(Mode mode);

// What GET /api/v1/status answers.
struct TwinStatus {
  // This run's id (every DDS sample carries it).
  uint64_t run_id = 0;
  // The run's seed.
  uint64_t seed = 0;
  Mode mode = Mode::kStopped;
  // Episode being played (or last played) and its next step.
  uint64_t episode = 0;
  uint64_t step = 0;
  // UAVs of the scenario, and those whose agent answered the last step taken.
  int num_uavs = 0;
  std::vector<int> matched_uavs;
  // The policy of the live swarm: the checkpoint offered to the agents (its id), else the
  // run's label (e.g. "dds").
  std::string policy;
  // Whether the DDS participant is up.
  bool participant_up = false;
  // For an offered checkpoint: its SHA-256, the episode it plays from and whether every
  // agent confirmed it.
  std::string policy_sha256;
  std::optional<uint32_t> policy_from_episode;
  bool policy_confirmed = false;
  // Why the last scenario put over HTTP could not start its run ("" when none failed): the
  // time, the scenario's size and the error; the twin went back to the scenario before it.
  std::string last_run_error;
};

// One command of POST /api/v1/control.
struct Command {
  enum class Kind { kStart, kPause, kResume, kStop, kStep, kReset };
  Kind kind = Kind::kPause;
  // Steps to advance (kStep), at least 1.
  uint64_t steps = 1;
  // Run seed for the new episode (kReset); none = the run's seed.
  std::optional<uint64_t> seed;
};

// Name of a command kind as the API takes it ("start", "pause", ...).
const char* command_name(Command::Kind kind);

// A scenario this twin cannot hold in memory, thrown by TwinControl::put_scenario (the API
// answers 422 with this message, which names the figure and the limit).
class ScenarioTooLarge : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Why a command or scenario was refused (the API answers 409 with this detail).
struct Refusal {
  std::string detail;
};

// One counter of the twin, from the one table of services/dds/counters.hpp.
struct CounterValue {
  // Field name (the JSON key; the Prometheus name is isac_<name>_total).
  std::string name;
  // What it counts, one line.
  std::string help;
  uint64_t value = 0;
};

// Cumulative counts of a duration histogram at fixed upper bounds (s), Prometheus-style.
struct LatencyBuckets {
  // Upper bounds (s), increasing; +Inf is implied.
  std::vector<double> upper_bounds_s;
  // Values at or below each bound.
  std::vector<uint64_t> cumulative;
  // Values recorded and their sum (s).
  uint64_t count = 0;
  double sum_s = 0;
  // Median and 99th percentile (s; 0 when empty).
  double p50_s = 0, p99_s = 0;
};

// The last step's metrics.
struct StepMetrics {
  double coverage = 0, instant_coverage = 0, reward = 0, efficiency = 0;
};

// What GET /api/v1/metrics and GET /metrics report.
struct TwinMetrics {
  // Steps and episodes taken since the twin started.
  uint64_t steps = 0, episodes = 0;
  // The last step's metrics, once a step was taken.
  std::optional<StepMetrics> last_step;
  // The last finished episode, once one finished.
  std::optional<EpisodeRecord> last_episode;
  // Every TwinCounters field, in IDL order.
  std::vector<CounterValue> counters;
  // Published observations -> last answer in, per step where every UAV answered.
  LatencyBuckets step_latency;
};

// The twin's part of the metrics answers as text (services/api/metrics_format.hpp), each
// made at most once, by the first reader that needs it.
struct TwinMetricsText {
  TwinMetricsText(std::function<std::string()> make_prometheus, std::function<std::string()> make_json)
      : prometheus(std::move(make_prometheus)), json(std::move(make_json)) {}
  // The Prometheus lines of the twin's metrics.
  OnceText prometheus;
  // The JSON object of the twin's metrics.
  OnceText json;
};

// The twin as the API sees it. Every method is called from HTTP threads, concurrently.
class TwinControl {
 public:
  virtual ~TwinControl() = default;
  // Where the run is now.
  virtual TwinStatus status() const = 0;
  // The scenario (validated config document) episodes use now, and the one queued by a PUT
  // for the next episode, if any.
  virtual nlohmann::json scenario() const = 0;
  virtual std::optional<nlohmann::json> pending_scenario() const = 0;
  // Queues an already validated config document for the next episode (or reset); a refusal
  // when this twin cannot play it (e.g. another number of UAVs than its agents serve); throws
  // ScenarioTooLarge when its run would not fit the memory this process may use.
  virtual std::optional<Refusal> put_scenario(const nlohmann::json& document) = 0;
  // The latest published state (the content of isac/state); null before the first.
  virtual nlohmann::json state_json() const = 0;
  // Metrics now.
  virtual TwinMetrics metrics() const = 0;
  // Metrics now as text; a twin that publishes steps makes it once per step for every
  // reader. By default: made from metrics() on every call.
  virtual std::shared_ptr<const TwinMetricsText> metrics_text() const;
  // Queues a command for the loop; a refusal when it cannot apply (e.g. step while running).
  virtual std::optional<Refusal> submit(const Command& command) = 0;
};

}  // namespace isac::api
