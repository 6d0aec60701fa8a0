// StoreRunHistory: services/api's RunHistory kept in the SQLite store (services/store), so the
// runs and episodes GET /api/v1/runs and /api/v1/episodes list outlive the process. Each
// write is one committed store transaction before it returns. Maps RunRecord / EpisodeRecord
// onto store::Run / store::Episode (uint64 run ids exact); the store stamps the times. An
// episode's store `seed` is the run seed it was played with (a reset may change it within a
// run); its world seed is sim::episode_world_seed(seed, episode), so both come back exact.
// Result fields an EpisodeRecord lacks are stored as defaults. DataFolderClaim holds the data
// folder for one twin and closes the runs a killed twin left open. No SQL here.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "services/api/run_history.hpp"
#include "services/store/store.hpp"

namespace isac::twin {

// RunHistory on a Store that outlives it. A write the store refuses (a full disk) does not stop
// the twin: it waits in a bounded queue, in order, and every later write first retries the
// queue (so episodes are written once space returns); store_health() says what is waiting.
class StoreRunHistory : public api::RunHistory {
 public:
  // Reads and writes `store`; at most `max_queued` writes wait for the store (beyond, the
  // newest are given up and counted).
  explicit StoreRunHistory(store::Store& store, size_t max_queued = 100000) : store_(store), max_queued_(max_queued) {}
  void begin_run(const api::RunRecord& run) override;
  void add_episode(const api::EpisodeRecord& episode) override;
  // Ends the run at the store's clock (`ended_at` is not used).
  void end_run(uint64_t run_id, const std::string& ended_at) override;
  std::vector<api::RunRecord> runs() const override;
  api::EpisodePage episodes(const api::EpisodeQuery& query) const override;
  // Retries the waiting writes now and says how the store is doing.
  api::StoreHealth store_health() const override;

 private:
  // One write for the store: a run's start or end, or an episode.
  struct Write {
    enum class Kind { kBegin, kEpisode, kEnd } kind;
    api::RunRecord run;
    api::EpisodeRecord episode;
  };
  // Queues `w` behind the waiting writes and writes what the store takes now.
  void write(Write w);
  // Writes the waiting writes, oldest first, until one fails (under mu_).
  void flush_locked() const;

  store::Store& store_;
  const size_t max_queued_;
  mutable std::mutex mu_;
  mutable std::deque<Write> waiting_;
  mutable api::StoreHealth health_;
};

// The data folder held by this twin (flock on DIR/isac-twin.lock, for the object's life): when it
// gets the lock, no other twin writes the folder, so a run without an end was left by a killed
// twin and is closed as aborted (store::Store::close_abandoned_runs); when another twin holds
// it, nothing is closed.
class DataFolderClaim {
 public:
  DataFolderClaim(store::Store& store, const std::filesystem::path& dir);
  ~DataFolderClaim();
  DataFolderClaim(const DataFolderClaim&) = delete;
  DataFolderClaim& operator=(const DataFolderClaim&) = delete;
  // Whether this twin holds the folder alone.
  bool held() const { return fd_ >= 0; }
  // The runs closed as aborted.
  const std::vector<store::Run>& closed() const { return closed_; }

 private:
  int fd_ = -1;
  std::vector<store::Run> closed_;
};

// A store run as the API's record.
api::RunRecord to_run_record(const store::Run& run);
// A store episode as the API's record (world seed derived from its seed and index).
api::EpisodeRecord to_episode_record(const store::Episode& episode);
// The API's episode record as a store episode (result fields the record lacks are defaults).
store::Episode to_store_episode(const api::EpisodeRecord& episode);

}  // namespace isac::twin
