#include "services/api/run_history.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <sstream>

namespace isac::api {

void MemoryRunHistory::begin_run(const RunRecord& run) {
  std::lock_guard<std::mutex> lock(mu_);
  runs_.push_back(run);
}

void MemoryRunHistory::add_episode(const EpisodeRecord& episode) {
  std::lock_guard<std::mutex> lock(mu_);
  episodes_.push_back(episode);
  for (RunRecord& r : runs_) {
    if (r.run_id == episode.run_id) ++r.episodes;
  }
}

void MemoryRunHistory::end_run(uint64_t run_id, const std::string& ended_at) {
  std::lock_guard<std::mutex> lock(mu_);
  for (RunRecord& r : runs_) {
    if (r.run_id == run_id) r.ended_at = ended_at;
  }
}

std::vector<RunRecord> MemoryRunHistory::runs() const {
  std::lock_guard<std::mutex> lock(mu_);
  return runs_;
}

EpisodePage MemoryRunHistory::episodes(const EpisodeQuery& query) const {
  std::lock_guard<std::mutex> lock(mu_);
  EpisodePage page;
  for (const EpisodeRecord& e : episodes_) {
    if (query.run_id && e.run_id != *query.run_id) continue;
    if (page.total >= query.offset && page.episodes.size() < query.limit) page.episodes.push_back(e);
    ++page.total;
  }
  return page;
}

std::string utc_now_rfc3339() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[96];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", utc.tm_year + 1900, utc.tm_mon + 1,
                utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, static_cast<int>(ms));
  return text;
}

nlohmann::json to_json(const EpisodeRecord& e) {
  return {{"run_id", e.run_id},
          {"episode", e.episode},
          {"seed", e.seed},
          {"world_seed", e.world_seed},
          {"steps", e.steps},
          {"coverage", e.coverage},
          {"instant_coverage_mean", e.instant_coverage_mean},
          {"discounted_reward", e.discounted_reward},
          {"total_reward", e.total_reward},
          {"efficiency", e.efficiency},
          {"missed_actions", e.missed_actions},
          {"finished_at", e.finished_at}};
}

nlohmann::json to_json(const RunRecord& r) {
  return {{"run_id", r.run_id},
          {"seed", r.seed},
          {"label", r.label},
          {"config", r.config},
          {"started_at", r.started_at},
          {"ended_at", r.ended_at.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.ended_at)},
          {"status", r.ended_at.empty() ? "running"
                     : r.aborted        ? "aborted"
                                        : "ended"},
          {"episodes", r.episodes}};
}

nlohmann::json to_json(const StoreHealth& h) {
  return {{"status", h.disk_full           ? "disk full"
                     : h.queued_writes > 0 ? "retrying"
                                           : "ok"},
          {"failed_writes", h.failed_writes},
          {"queued_writes", h.queued_writes},
          {"dropped_writes", h.dropped_writes},
          {"last_error", h.last_error.empty() ? nlohmann::json(nullptr) : nlohmann::json(h.last_error)}};
}

std::string to_prometheus(const StoreHealth& h) {
  std::string out;
  const auto metric = [&out](const char* name, const char* type, const char* help, uint64_t value) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" + name + " " +
           std::to_string(value) + "\n";
  };
  metric("isac_store_disk_full", "gauge", "1 while the store's disk is full (writes wait in a queue).", h.disk_full);
  metric("isac_store_failed_writes_total", "counter", "Store writes that failed (each is retried).", h.failed_writes);
  metric("isac_store_queued_writes", "gauge", "Writes (episodes, run starts and ends) waiting for the store.",
         h.queued_writes);
  metric("isac_store_dropped_writes_total", "counter",
         "Writes given up because the wait queue was full (never acknowledged).", h.dropped_writes);
  return out;
}

std::string episodes_csv(const std::vector<EpisodeRecord>& episodes) {
  std::ostringstream out;
  out.precision(17);
  out << "run_id,episode,seed,world_seed,steps,coverage,instant_coverage_mean,discounted_reward,total_reward,"
         "efficiency,missed_actions,finished_at\n";
  for (const EpisodeRecord& e : episodes) {
    out << e.run_id << ',' << e.episode << ',' << e.seed << ',' << e.world_seed << ',' << e.steps << ',' << e.coverage
        << ',' << e.instant_coverage_mean << ',' << e.discounted_reward << ',' << e.total_reward << ',' << e.efficiency
        << ',' << e.missed_actions << ',' << e.finished_at << '\n';
  }
  return out.str();
}

}  // namespace isac::api
