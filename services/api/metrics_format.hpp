// Metrics formats: what GET /metrics (Prometheus text 0.0.4) and GET /api/v1/metrics (JSON)
// answer. Each answer is the twin's part, which changes once per step and is serialized once
// per step for every reader (TwinControl::metrics_text), followed by the parts that change
// per request: the HTTP request counts and the training jobs.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "services/api/twin_control.hpp"

namespace isac::jobs {
// services/jobs/job_control.hpp
struct JobMetrics;
}  // namespace isac::jobs

namespace isac::api {

// Requests answered, by (route, status).
using RequestCounts = std::map<std::pair<std::string, int>, uint64_t>;

// The twin's part of the Prometheus text: the step and episode gauges, the counters and the
// step-latency histogram.
std::string twin_metrics_prometheus(const TwinMetrics& metrics);
// The twin's part of the JSON object: steps, episodes, last_step, last_episode, counters,
// step_latency_s.
nlohmann::json twin_metrics_object(const TwinMetrics& metrics);
// Both parts as text made once, by the first reader that needs each.
std::shared_ptr<const TwinMetricsText> make_twin_metrics_text(TwinMetrics metrics);

// The metrics in the Prometheus text format 0.0.4 (GET /metrics); `jobs` adds the training
// jobs' (when the twin runs jobs).
std::string metrics_text(const TwinMetricsText& twin, const RequestCounts& requests,
                         const jobs::JobMetrics* jobs = nullptr);
std::string metrics_text(const TwinMetrics& metrics, const RequestCounts& requests,
                         const jobs::JobMetrics* jobs = nullptr);
// The metrics as JSON text (GET /api/v1/metrics): the twin's object with http_requests and
// (when the twin runs jobs) training added.
std::string metrics_json_text(const TwinMetricsText& twin, const RequestCounts& requests,
                              const jobs::JobMetrics* jobs = nullptr);
// The same as a JSON tree.
nlohmann::json metrics_json(const TwinMetrics& metrics, const RequestCounts& requests,
                            const jobs::JobMetrics* jobs = nullptr);

}  // namespace isac::api
