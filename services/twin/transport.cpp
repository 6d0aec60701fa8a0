#include "services/twin/transport.hpp"

#include <algorithm>
#include <cstring>
#include <mutex>

namespace isac::twin {

namespace fdds = eprosima::fastdds::dds;
using RC = eprosima::fastrtps::types::ReturnCode_t;

int64_t SupersededCounter::note(const fdds::SampleInfo& info) {
  const int64_t sequence = info.sample_identity.sequence_number().to64long();
  auto [it, first] = writers_.try_emplace(info.sample_identity.writer_guid());
  Writer& w = it->second;
  if (first) {
    w.lowest = w.highest = sequence;
  } else {
    w.lowest = std::min(w.lowest, sequence);
    w.highest = std::max(w.highest, sequence);
  }
  ++w.taken;
  const uint64_t span = static_cast<uint64_t>(w.highest - w.lowest + 1);
  const uint64_t missing = span > w.taken ? span - w.taken : 0;
  const int64_t delta = static_cast<int64_t>(missing) - static_cast<int64_t>(w.counted);
  w.counted = missing;
  return delta;
}

AgentId agent_of(const fdds::SampleInfo& info) {
  AgentId id;
  const auto& prefix = info.sample_identity.writer_guid().guidPrefix;
  std::memcpy(id.data(), prefix.value, id.size());
  return id;
}

namespace {

// Observations on isac/observation (one writer per UAV), answers from isac/action and isac/message.
class PerUavTransport : public Transport {
 public:
  PerUavTransport(dds::Participant& participant, const sim::Model& model, AnswerSink& sink, dds::DdsHealth& health)
      : model_(model),
        sink_(sink),
        observation_listener_(health, "isac/observation writer"),
        action_listener_(health, "isac/action reader",
                         [this](fdds::DataReader* r) { take<isac::msg::Action>(r, AnswerKind::kAction); }),
        message_listener_(health, "isac/message reader",
                          [this](fdds::DataReader* r) { take<isac::msg::Message>(r, AnswerKind::kMessage); }),
        observations_(model.num_uavs) {
    for (int m = 0; m < model.num_uavs; ++m) {
      writers_.push_back(
          participant.writer(dds::Channel::kObservation, &observation_listener_, {dds::uav_partition(m)}));
    }
    participant.reader(dds::Channel::kAction, &action_listener_);
    participant.reader(dds::Channel::kMessage, &message_listener_);
  }

  void publish(const sim::BatchState& state, const dds::WireStep& at, uint64_t seed) override {
    for (int m = 0; m < model_.num_uavs; ++m) {
      dds::fill_observation(model_, state, m, at, seed, observations_[m]);
      writers_[m]->write(&observations_[m]);
    }
  }

  void resend(const std::vector<int>& uavs) override {
    for (int m : uavs) writers_[m]->write(&observations_[m]);
  }

  bool batched() const override { return false; }

 private:
  // Takes the actions or messages of `reader`, counting superseded ones per writer.
  template <class Sample>
  void take(fdds::DataReader* reader, AnswerKind kind) {
    // One sample object per Fast DDS thread and kind, reused: no construction per callback.
    thread_local Sample sample;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == RC::RETCODE_OK) {
      int64_t delta = 0;
      {
        std::lock_guard<std::mutex> lock(mu_);
        delta = (kind == AnswerKind::kAction ? action_sequences_ : message_sequences_).note(info);
      }
      sink_.add_superseded(kind, delta);
      if (info.valid_data) sink_.take_answer(sample, agent_of(info));
    }
  }

  const sim::Model& model_;
  AnswerSink& sink_;
  dds::CountingWriterListener observation_listener_;
  dds::CountingReaderListener action_listener_, message_listener_;
  std::vector<fdds::DataWriter*> writers_;
  std::vector<isac::msg::Observation> observations_;
  // Sequence numbers per answering writer (Fast DDS may call from several threads).
  std::mutex mu_;
  SupersededCounter action_sequences_, message_sequences_;
};

// Observations as one isac/observation_batch sample per step, answers from isac/answer_batch.
class BatchedTransport : public Transport {
 public:
  BatchedTransport(dds::Participant& participant, const sim::Model& model, AnswerSink& sink, dds::DdsHealth& health)
      : model_(model),
        sink_(sink),
        observation_listener_(health, "isac/observation writer"),
        batch_listener_(health, "isac/answer_batch reader", [this](fdds::DataReader* r) { take(r); }) {
    writer_ = participant.writer(dds::Channel::kObservationBatch, &observation_listener_);
    participant.reader(dds::Channel::kAnswerBatch, &batch_listener_);
  }

  void publish(const sim::BatchState& state, const dds::WireStep& at, uint64_t seed) override {
    dds::fill_observation_batch(model_, state, at, seed, batch_);
    writer_->write(&batch_);
  }

  void resend(const std::vector<int>& uavs) override {
    if (!uavs.empty()) writer_->write(&batch_);
  }

  bool batched() const override { return true; }

 private:
  // Takes agents' answer batches: each entry is the message, then the action, of one UAV. A
  // malformed batch is one rejected action; batches never taken count as superseded actions.
  void take(fdds::DataReader* reader) {
    thread_local isac::msg::AnswerBatch batch;
    thread_local isac::msg::Action action;
    thread_local isac::msg::Message message;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&batch, &info) == RC::RETCODE_OK) {
      int64_t delta = 0;
      {
        std::lock_guard<std::mutex> lock(mu_);
        delta = sequences_.note(info);
      }
      sink_.add_superseded(AnswerKind::kAction, delta);
      if (!info.valid_data) continue;
      const std::string misfit = dds::answer_batch_misfit(model_, batch);
      if (!misfit.empty()) {
        sink_.reject_batch(misfit);
        continue;
      }
      const AgentId agent = agent_of(info);
      for (size_t i = 0; i < batch.uav_ids().size(); ++i) {
        dds::answer_of(model_, batch, i, action, message);
        sink_.take_answer(message, agent);
        sink_.take_answer(action, agent);
      }
    }
  }

  const sim::Model& model_;
  AnswerSink& sink_;
  dds::CountingWriterListener observation_listener_;
  dds::CountingReaderListener batch_listener_;
  fdds::DataWriter* writer_ = nullptr;
  isac::msg::ObservationBatch batch_;
  std::mutex mu_;
  SupersededCounter sequences_;
};

}  // namespace

std::unique_ptr<Transport> make_transport(bool batched, dds::Participant& participant, const sim::Model& model,
                                          AnswerSink& sink, dds::DdsHealth& health) {
  if (batched) return std::make_unique<BatchedTransport>(participant, model, sink, health);
  return std::make_unique<PerUavTransport>(participant, model, sink, health);
}

}  // namespace isac::twin
