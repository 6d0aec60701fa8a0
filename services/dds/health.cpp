#include "services/dds/health.hpp"

#include <cstdio>
#include <mutex>

#include <fastdds/dds/core/policy/QosPolicies.hpp>

namespace isac::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {

std::mutex g_log_mutex;
std::string g_program = "isac";
std::atomic<bool> g_verbose{false};

std::string policy_name(fdds::QosPolicyId_t id) {
  switch (id) {
    case fdds::DURABILITY_QOS_POLICY_ID:
      return "durability";
    case fdds::DEADLINE_QOS_POLICY_ID:
      return "deadline";
    case fdds::LIVELINESS_QOS_POLICY_ID:
      return "liveliness";
    case fdds::RELIABILITY_QOS_POLICY_ID:
      return "reliability";
    case fdds::OWNERSHIP_QOS_POLICY_ID:
      return "ownership";
    case fdds::DESTINATIONORDER_QOS_POLICY_ID:
      return "destination order";
    case fdds::LATENCYBUDGET_QOS_POLICY_ID:
      return "latency budget";
    case fdds::PRESENTATION_QOS_POLICY_ID:
      return "presentation";
    case fdds::DATAREPRESENTATION_QOS_POLICY_ID:
      return "data representation";
    default:
      return "policy " + std::to_string(static_cast<int>(id));
  }
}

}  // namespace

void set_log_identity(const std::string& program, bool verbose) {
  std::lock_guard<std::mutex> lock(g_log_mutex);
  g_program = program;
  g_verbose = verbose;
}

bool log_verbose() { return g_verbose.load(); }

void log_line(const std::string& text) {
  std::lock_guard<std::mutex> lock(g_log_mutex);
  std::fprintf(stderr, "%s: %s\n", g_program.c_str(), text.c_str());
  std::fflush(stderr);
}

void CountingWriterListener::on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& info) {
  matched_ = info.current_count;
  if (log_verbose()) {
    log_line(what_ + ": " + (info.current_count_change > 0 ? "reader matched" : "reader gone") + ", " +
             std::to_string(info.current_count) + " matched");
  }
}

void CountingWriterListener::on_offered_incompatible_qos(fdds::DataWriter*,
                                                         const fdds::OfferedIncompatibleQosStatus& status) {
  ++health_.incompatible_qos;
  log_line(what_ + ": a reader requested incompatible QoS (" + policy_name(status.last_policy_id) + "), " +
           std::to_string(status.total_count) + " so far");
}

void CountingReaderListener::on_data_available(fdds::DataReader* reader) {
  if (on_data_) on_data_(reader);
}

void CountingReaderListener::on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& info) {
  matched_ = info.current_count;
  if (log_verbose()) {
    log_line(what_ + ": " + (info.current_count_change > 0 ? "writer matched" : "writer gone") + ", " +
             std::to_string(info.current_count) + " matched");
  }
}

void CountingReaderListener::on_requested_incompatible_qos(fdds::DataReader*,
                                                           const fdds::RequestedIncompatibleQosStatus& status) {
  ++health_.incompatible_qos;
  log_line(what_ + ": a writer offered incompatible QoS (" + policy_name(status.last_policy_id) + "), " +
           std::to_string(status.total_count) + " so far");
}

void CountingReaderListener::on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) {
  health_.samples_lost += static_cast<uint64_t>(status.total_count_change > 0 ? status.total_count_change : 0);
  if (log_verbose() || status.total_count == status.total_count_change) {
    log_line(what_ + ": " + std::to_string(status.total_count) + " sample(s) lost so far");
  }
}

void CountingReaderListener::on_sample_rejected(fdds::DataReader*, const fdds::SampleRejectedStatus& status) {
  health_.samples_rejected += status.total_count_change;
  log_line(what_ + ": " + std::to_string(status.total_count) + " sample(s) rejected so far");
}

}  // namespace isac::dds
