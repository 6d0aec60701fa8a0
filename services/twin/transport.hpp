// Transport: how one twin's steps travel over DDS, behind one interface with two kinds of
// sample. PerUavTransport writes each UAV's observation on isac/observation (one writer per
// UAV, in partition "uav/<id>") and takes isac/action and isac/message samples; the
// BatchedTransport (isac-twin --batched) writes every UAV's observation of a step as one
// isac/observation_batch sample and takes isac/answer_batch samples (one per agent and step),
// each entry handed on as the per-UAV message, then action. Either way every answer reaches
// the AnswerSink with the agent that wrote it, and answers a writer wrote that were never
// taken (KEEP_LAST replaced them) are counted as superseded.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/wire.hpp"
#include "services/sim/world.hpp"
#include "services/twin/answers.hpp"

namespace isac::twin {

// Where a transport delivers the answers it takes (called from Fast DDS threads).
class AnswerSink {
 public:
  virtual ~AnswerSink() = default;
  // An answer of `agent` for some step (checked by the sink).
  virtual void take_answer(const isac::msg::Action& action, const AgentId& agent) = 0;
  virtual void take_answer(const isac::msg::Message& message, const AgentId& agent) = 0;
  // An answer batch that does not fit the scenario (`why`): one rejected action.
  virtual void reject_batch(const std::string& why) = 0;
  // Changes the superseded count of actions or messages by `delta` (may be negative: a
  // late sample moves one answer from superseded back to received).
  virtual void add_superseded(AnswerKind kind, int64_t delta) = 0;
};

// What was taken from one answering writer: its lowest and highest sequence numbers and how
// many samples; the numbers between them that were never taken are superseded answers.
class SupersededCounter {
 public:
  // Notes a sample of `info`'s writer; returns the change of that writer's superseded count.
  // Samples of different instances (UAVs) can be taken out of sequence order, so the count is
  // the range minus what was taken. Disposals and unregistrations take sequence numbers too.
  int64_t note(const eprosima::fastdds::dds::SampleInfo& info);

 private:
  struct Writer {
    int64_t lowest = 0, highest = 0;
    uint64_t taken = 0;
    // The superseded count this writer has contributed so far.
    uint64_t counted = 0;
  };
  std::map<eprosima::fastrtps::rtps::GUID_t, Writer> writers_;
};

// The agent (participant GUID prefix) that wrote a sample.
AgentId agent_of(const eprosima::fastdds::dds::SampleInfo& info);

// The step data path of one twin.
class Transport {
 public:
  virtual ~Transport() = default;
  // Writes every UAV's observation of step `at` of `state` (environment 0), with run seed `seed`.
  virtual void publish(const sim::BatchState& state, const dds::WireStep& at, uint64_t seed) = 0;
  // Writes again the last observations of `uavs` (they have not answered the open step).
  virtual void resend(const std::vector<int>& uavs) = 0;
  // Whether the observations travel batched (ScenarioInfo.batched_samples).
  virtual bool batched() const = 0;
};

// Makes the transport of `model` on `participant` (batched or per UAV), delivering answers to
// `sink`; its endpoints' faults are counted in `health`. `participant`, `model`, `sink` and
// `health` must outlive it; the participant's deletion stops its callbacks.
std::unique_ptr<Transport> make_transport(bool batched, dds::Participant& participant, const sim::Model& model,
                                          AnswerSink& sink, dds::DdsHealth& health);

}  // namespace isac::twin
