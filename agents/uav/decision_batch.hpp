// DecisionBatch: the open step's observations of an agent's served UAVs, without DDS. An
// agent answers every served UAV of a step with one backend call: each UAV's observation and
// adapted messages go into its slot (storage reused step after step); the batch is decided
// once every expected UAV is in, or when a later step (or another run) overtakes it, and an
// observation of a step the batch has passed is not answered. take() hands the contents over
// as contiguous rows in increasing UAV order, as PolicyBackend::act_batch wants them.
#pragma once

#include <cstddef>
#include <map>
#include <vector>

#include "services/dds/wire.hpp"

namespace isac::uav {

class DecisionBatch {
 public:
  // One served UAV's observation and adapted messages (filled by the caller).
  struct Slot {
    bool present = false;
    std::vector<float> observation, adapted;
  };

  // UAVs in the open batch.
  size_t size() const { return count_; }
  // The open batch's step, and whether its observations came in an observation batch (a
  // --batched twin: it is answered with one isac/answer_batch sample).
  const dds::WireStep& step() const { return at_; }
  bool batched() const { return batched_; }
  // Whether `at` is a later step than the open batch's (or of another run): then the batch
  // will not complete and is to be decided as it is.
  bool overtaken_by(const dds::WireStep& at) const;
  // Whether `at` is an earlier step of the open batch's run: not to be answered.
  bool behind(const dds::WireStep& at) const;
  // The slot of UAV `uav` for step `at` to fill, marked present; null when that UAV is in
  // the batch already (a copy the twin re-sent).
  Slot* enter(int uav, const dds::WireStep& at, bool batched);
  // Takes UAV `uav` out of the open batch (another agent serves it).
  void remove(int uav);
  // Hands the batch over (ids ascending, their observations and adapted messages as
  // contiguous rows) and empties it.
  void take(std::vector<int>& ids, std::vector<float>& observations, std::vector<float>& adapted);

 private:
  std::map<int, Slot> slots_;
  size_t count_ = 0;
  dds::WireStep at_;
  bool batched_ = false;
};

}  // namespace isac::uav
