// Health: the DDS faults of one program, logged and counted, never silent. Writer and reader
// listeners count incompatible QoS (offered or requested), lost and rejected samples, and log
// every match change when verbose; log_line is the one stderr logger of the DDS programs.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>

namespace isac::dds {

// Sets the prefix of every log line (the program name) and whether match changes are logged.
void set_log_identity(const std::string& program, bool verbose);
// Whether match changes and other chatter are logged.
bool log_verbose();
// Writes "<program>: <text>" to stderr as one line (thread-safe).
void log_line(const std::string& text);

// Counters of the DDS faults seen by one program.
struct DdsHealth {
  // Offered (writer) or requested (reader) incompatible QoS events.
  std::atomic<uint64_t> incompatible_qos{0};
  // Samples the middleware reports lost (gaps on a reader).
  std::atomic<uint64_t> samples_lost{0};
  // Samples rejected by a reader's resource limits.
  std::atomic<uint64_t> samples_rejected{0};
};

// Writer listener that logs and counts QoS incompatibilities and logs matches when verbose.
class CountingWriterListener : public eprosima::fastdds::dds::DataWriterListener {
 public:
  // `what` names the writer in log lines, e.g. "isac/state writer".
  CountingWriterListener(DdsHealth& health, std::string what) : health_(health), what_(std::move(what)) {}
  void on_publication_matched(eprosima::fastdds::dds::DataWriter* writer,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& info) override;
  void on_offered_incompatible_qos(eprosima::fastdds::dds::DataWriter* writer,
                                   const eprosima::fastdds::dds::OfferedIncompatibleQosStatus& status) override;
  // Readers currently matched.
  int matched() const { return matched_.load(); }

 private:
  DdsHealth& health_;
  std::string what_;
  std::atomic<int> matched_{0};
};

// Reader listener that logs and counts QoS incompatibilities, lost and rejected samples, and
// hands data to `on_data` (called on a Fast DDS thread).
class CountingReaderListener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  using DataCallback = std::function<void(eprosima::fastdds::dds::DataReader*)>;
  CountingReaderListener(DdsHealth& health, std::string what, DataCallback on_data)
      : health_(health), what_(std::move(what)), on_data_(std::move(on_data)) {}
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override;
  void on_subscription_matched(eprosima::fastdds::dds::DataReader* reader,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& info) override;
  void on_requested_incompatible_qos(eprosima::fastdds::dds::DataReader* reader,
                                     const eprosima::fastdds::dds::RequestedIncompatibleQosStatus& status) override;
  void on_sample_lost(eprosima::fastdds::dds::DataReader* reader,
                      const eprosima::fastdds::dds::SampleLostStatus& status) override;
  void on_sample_rejected(eprosima::fastdds::dds::DataReader* reader,
                          const eprosima::fastdds::dds::SampleRejectedStatus& status) override;
  // Writers currently matched.
  int matched() const { return matched_.load(); }

 private:
  DdsHealth& health_;
  std::string what_;
  DataCallback on_data_;
  std::atomic<int> matched_{0};
};

}  // namespace isac::dds
