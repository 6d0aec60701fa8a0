#include "services/twin/store_history.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>

#include <sys/file.h>

#include "services/sim/world.hpp"

namespace isac::twin {

api::RunRecord to_run_record(const store::Run& run) {
  api::RunRecord r;
  r.run_id = run.id;
  r.seed = run.seed;
  r.label = run.label;
  r.config = run.config;
  r.started_at = run.started_at;
  r.ended_at = run.ended_at.value_or("");
  r.aborted = run.aborted;
  r.episodes = static_cast<uint64_t>(run.episodes);
  return r;
}

api::EpisodeRecord to_episode_record(const store::Episode& episode) {
  api::EpisodeRecord r;
  r.run_id = episode.run_id;
  r.episode = static_cast<uint64_t>(episode.episode);
  r.seed = episode.seed;
  r.world_seed = sim::episode_world_seed(episode.seed, r.episode);
  r.steps = static_cast<uint64_t>(episode.result.steps);
  r.coverage = episode.result.coverage;
  r.instant_coverage_mean = episode.result.instant_coverage_mean;
  r.discounted_reward = episode.result.discounted_reward;
  r.total_reward = episode.result.total_reward;
  r.efficiency = episode.result.efficiency;
  r.missed_actions = static_cast<uint64_t>(episode.missed_actions);
  r.finished_at = episode.finished_at;
  return r;
}

store::Episode to_store_episode(const api::EpisodeRecord& episode) {
  store::Episode e;
  e.run_id = episode.run_id;
  e.episode = static_cast<int64_t>(episode.episode);
  e.seed = episode.seed;
  e.result.steps = static_cast<int>(episode.steps);
  e.result.coverage = episode.coverage;
  e.result.instant_coverage_mean = episode.instant_coverage_mean;
  e.result.discounted_reward = episode.discounted_reward;
  e.result.total_reward = episode.total_reward;
  e.result.efficiency = episode.efficiency;
  e.missed_actions = static_cast<int64_t>(episode.missed_actions);
  return e;
}

void StoreRunHistory::begin_run(const api::RunRecord& run) { write({Write::Kind::kBegin, run, {}}); }

void StoreRunHistory::add_episode(const api::EpisodeRecord& episode) { write({Write::Kind::kEpisode, {}, episode}); }

void StoreRunHistory::end_run(uint64_t run_id, const std::string& /*ended_at*/) {
  api::RunRecord run;
  run.run_id = run_id;
  write({Write::Kind::kEnd, run, {}});
}

void StoreRunHistory::write(Write w) {
  std::lock_guard<std::mutex> lock(mu_);
  if (waiting_.size() >= max_queued_) {
    ++health_.dropped_writes;
    return;
  }
  waiting_.push_back(std::move(w));
  flush_locked();
}

void StoreRunHistory::flush_locked() const {
  while (!waiting_.empty()) {
    const Write& w = waiting_.front();
    try {
      switch (w.kind) {
        case Write::Kind::kBegin:
          store_.begin_run(w.run.run_id, w.run.seed, w.run.label, w.run.config);
          break;
        case Write::Kind::kEpisode:
          store_.add_episode(to_store_episode(w.episode));
          break;
        case Write::Kind::kEnd:
          store_.end_run(w.run.run_id);
          break;
      }
    } catch (const store::StoreConflict&) {
      // Written already (a write that failed after its commit): nothing is left to do.
    } catch (const store::StoreNotFound&) {
      // The run of an episode or end whose start was given up: given up too.
      ++health_.dropped_writes;
    } catch (const store::StoreError& e) {
      ++health_.failed_writes;
      health_.disk_full = store::is_disk_full(e);
      health_.last_error = e.what();
      health_.queued_writes = waiting_.size();
      return;
    }
    waiting_.pop_front();
  }
  health_.disk_full = false;
  health_.queued_writes = 0;
}

api::StoreHealth StoreRunHistory::store_health() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!waiting_.empty()) flush_locked();
  return health_;
}

std::vector<api::RunRecord> StoreRunHistory::runs() const {
  // The store lists newest first; the API oldest first.
  std::vector<store::Run> stored = store_.list_runs();
  std::vector<api::RunRecord> records;
  records.reserve(stored.size());
  for (auto it = stored.rbegin(); it != stored.rend(); ++it) records.push_back(to_run_record(*it));
  return records;
}

api::EpisodePage StoreRunHistory::episodes(const api::EpisodeQuery& query) const {
  store::EpisodeQuery q;
  q.run_id = query.run_id;
  api::EpisodePage page;
  if (query.run_id) {
    // One run: the store's episode order is the API's, so it pages.
    q.limit = static_cast<int64_t>(std::min<uint64_t>(query.limit, INT64_MAX));
    q.offset = static_cast<int64_t>(std::min<uint64_t>(query.offset, INT64_MAX));
    const store::EpisodePage stored = store_.list_episodes(q);
    page.total = static_cast<uint64_t>(stored.total);
    for (const store::Episode& e : stored.episodes) page.episodes.push_back(to_episode_record(e));
    return page;
  }
  // Every run: the store lists newest run first, the API oldest run first (episode order
  // within a run in both), so the runs' blocks are reversed before paging.
  const store::EpisodePage stored = store_.list_episodes(q);
  std::vector<const store::Episode*> ordered;
  ordered.reserve(stored.episodes.size());
  size_t block_end = stored.episodes.size();
  while (block_end > 0) {
    size_t block_start = block_end - 1;
    while (block_start > 0 && stored.episodes[block_start - 1].run_id == stored.episodes[block_end - 1].run_id) {
      --block_start;
    }
    for (size_t i = block_start; i < block_end; ++i) ordered.push_back(&stored.episodes[i]);
    block_end = block_start;
  }
  page.total = ordered.size();
  for (uint64_t i = query.offset; i < ordered.size() && page.episodes.size() < query.limit; ++i) {
    page.episodes.push_back(to_episode_record(*ordered[i]));
  }
  return page;
}

DataFolderClaim::DataFolderClaim(store::Store& store, const std::filesystem::path& dir) {
  const std::string path = (dir / "isac-twin.lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (fd_ >= 0) closed_ = store.close_abandoned_runs();
}

DataFolderClaim::~DataFolderClaim() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace isac::twin
