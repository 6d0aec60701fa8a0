#include "services/api/metrics_format.hpp"

#include <charconv>

#include "services/jobs/job_control.hpp"

namespace isac::api {

namespace {

// Appends a Prometheus sample value.
void append_number(std::string& out, double v) {
  char text[64];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  out.append(text, end);
}

// Appends an integer.
void append_integer(std::string& out, uint64_t v) {
  char text[24];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  out.append(text, end);
}

// Appends one metric's HELP and TYPE lines and its single sample.
void single_metric(std::string& out, std::string_view name, std::string_view type, std::string_view help,
                   double value) {
  out.append("# HELP ").append(name).append(" ").append(help).append("\n# TYPE ").append(name).append(" ");
  out.append(type).append("\n").append(name).append(" ");
  append_number(out, value);
  out += '\n';
}

// The HTTP request counts' lines.
std::string requests_prometheus(const RequestCounts& requests) {
  std::string out =
      "# HELP isac_http_requests_total HTTP requests answered, by route and status.\n"
      "# TYPE isac_http_requests_total counter\n";
  for (const auto& [key, count] : requests) {
    out.append("isac_http_requests_total{route=\"").append(key.first).append("\",status=\"");
    append_integer(out, static_cast<uint64_t>(key.second));
    out.append("\"} ");
    append_integer(out, count);
    out += '\n';
  }
  return out;
}

// The training jobs' lines.
std::string jobs_prometheus(const jobs::JobMetrics& jobs) {
  std::string out = "# HELP isac_training_jobs Training jobs, by state.\n# TYPE isac_training_jobs gauge\n";
  for (const auto& [state, count] : jobs.training_by_state) {
    out.append("isac_training_jobs{state=\"").append(state).append("\"} ");
    append_integer(out, count);
    out += '\n';
  }
  single_metric(out, "isac_training_epoch", "gauge", "Epochs the running training job finished (0 when none runs).",
                static_cast<double>(jobs.running_epoch.value_or(0)));
  single_metric(out, "isac_training_coverage_ratio", "gauge",
                "Mean coverage of the running training job's last epoch (0 when none runs).",
                jobs.running_coverage.value_or(0.0));
  return out;
}

// The HTTP request counts as JSON.
nlohmann::json requests_json(const RequestCounts& requests) {
  nlohmann::json http = nlohmann::json::array();
  for (const auto& [key, count] : requests)
    http.push_back({{"route", key.first}, {"status", key.second}, {"count", count}});
  return http;
}

// The training jobs as JSON.
nlohmann::json jobs_json(const jobs::JobMetrics& jobs) {
  nlohmann::json by_state = nlohmann::json::object();
  for (const auto& [state, count] : jobs.training_by_state) by_state[state] = count;
  return {{"jobs", by_state},
          // 0 when no job runs, as in the Prometheus text.
          {"running_epoch", jobs.running_epoch.value_or(0)},
          {"running_coverage", jobs.running_coverage.value_or(0.0)}};
}

}  // namespace

std::shared_ptr<const TwinMetricsText> TwinControl::metrics_text() const { return make_twin_metrics_text(metrics()); }

std::string twin_metrics_prometheus(const TwinMetrics& m) {
  std::string out;
  out.reserve(4096);
  const StepMetrics step = m.last_step.value_or(StepMetrics{});
  single_metric(out, "isac_step_coverage_ratio", "gauge", "Coverage after the last step (fraction of targets).",
                step.coverage);
  single_metric(out, "isac_step_instant_coverage_ratio", "gauge",
                "Instantaneous coverage of the last step (fraction of targets).", step.instant_coverage);
  single_metric(out, "isac_step_reward", "gauge", "Reward of the last step.", step.reward);
  single_metric(out, "isac_step_efficiency_ratio", "gauge", "Communication efficiency of the last step.",
                step.efficiency);
  const EpisodeRecord episode = m.last_episode.value_or(EpisodeRecord{});
  single_metric(out, "isac_episode_coverage_ratio", "gauge", "Coverage of the last finished episode.",
                episode.coverage);
  single_metric(out, "isac_episode_instant_coverage_ratio", "gauge",
                "Mean instantaneous coverage of the last finished episode.", episode.instant_coverage_mean);
  single_metric(out, "isac_episode_reward", "gauge", "Discounted reward of the last finished episode.",
                episode.discounted_reward);
  single_metric(out, "isac_episode_efficiency_ratio", "gauge", "Communication efficiency of the last finished episode.",
                episode.efficiency);
  for (const CounterValue& c : m.counters) {
    single_metric(out, "isac_twin_" + c.name + "_total", "counter", c.help, static_cast<double>(c.value));
  }
  const LatencyBuckets& h = m.step_latency;
  out +=
      "# HELP isac_step_latency_seconds Observations published to the last answer in, per step every UAV "
      "answered.\n# TYPE isac_step_latency_seconds histogram\n";
  for (size_t i = 0; i < h.upper_bounds_s.size(); ++i) {
    out += "isac_step_latency_seconds_bucket{le=\"";
    append_number(out, h.upper_bounds_s[i]);
    out += "\"} ";
    append_integer(out, h.cumulative[i]);
    out += '\n';
  }
  out += "isac_step_latency_seconds_bucket{le=\"+Inf\"} ";
  append_integer(out, h.count);
  out += "\nisac_step_latency_seconds_sum ";
  append_number(out, h.sum_s);
  out += "\nisac_step_latency_seconds_count ";
  append_integer(out, h.count);
  out += '\n';
  return out;
}

nlohmann::json twin_metrics_object(const TwinMetrics& m) {
  nlohmann::json counters = nlohmann::json::object();
  for (const CounterValue& c : m.counters) counters[c.name] = c.value;
  nlohmann::json buckets = nlohmann::json::array();
  for (size_t i = 0; i < m.step_latency.upper_bounds_s.size(); ++i) {
    buckets.push_back({{"le_s", m.step_latency.upper_bounds_s[i]}, {"count", m.step_latency.cumulative[i]}});
  }
  nlohmann::json j = {{"steps", m.steps},
                      {"episodes", m.episodes},
                      {"last_step", nullptr},
                      {"last_episode", nullptr},
                      {"counters", counters},
                      {"step_latency_s",
                       {{"count", m.step_latency.count},
                        {"sum", m.step_latency.sum_s},
                        {"p50", m.step_latency.p50_s},
                        {"p99", m.step_latency.p99_s},
                        {"buckets", buckets}}}};
  if (m.last_step) {
    j["last_step"] = {{"coverage", m.last_step->coverage},
                      {"instant_coverage", m.last_step->instant_coverage},
                      {"reward", m.last_step->reward},
                      {"efficiency", m.last_step->efficiency}};
  }
  if (m.last_episode) j["last_episode"] = to_json(*m.last_episode);
  return j;
}

std::shared_ptr<const TwinMetricsText> make_twin_metrics_text(TwinMetrics metrics) {
  auto shared = std::make_shared<const TwinMetrics>(std::move(metrics));
  return std::make_shared<const TwinMetricsText>([shared] { return twin_metrics_prometheus(*shared); },
                                                 [shared] { return twin_metrics_object(*shared).dump(); });
}

std::string metrics_text(const TwinMetricsText& twin, const RequestCounts& requests, const jobs::JobMetrics* jobs) {
  const std::string& head = twin.prometheus.text();
  std::string out;
  out.reserve(head.size() + 128 * requests.size() + 1024);
  out += head;
  out += requests_prometheus(requests);
  if (jobs) out += jobs_prometheus(*jobs);
  return out;
}

std::string metrics_text(const TwinMetrics& metrics, const RequestCounts& requests, const jobs::JobMetrics* jobs) {
  return metrics_text(*make_twin_metrics_text(metrics), requests, jobs);
}

std::string metrics_json_text(const TwinMetricsText& twin, const RequestCounts& requests,
                              const jobs::JobMetrics* jobs) {
  // The twin's object without its closing brace, then the parts of this request.
  const std::string& object = twin.json.text();
  std::string out(object, 0, object.empty() ? 0 : object.size() - 1);
  out += ",\"http_requests\":";
  out += requests_json(requests).dump();
  if (jobs) {
    out += ",\"training\":";
    out += jobs_json(*jobs).dump();
  }
  out += '}';
  return out;
}

nlohmann::json metrics_json(const TwinMetrics& metrics, const RequestCounts& requests, const jobs::JobMetrics* jobs) {
  nlohmann::json j = twin_metrics_object(metrics);
  j["http_requests"] = requests_json(requests);
  if (jobs) j["training"] = jobs_json(*jobs);
  return j;
}

}  // namespace isac::api
