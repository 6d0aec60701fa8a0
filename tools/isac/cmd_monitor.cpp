// isac monitor: a DDS subscriber that prints the twin's isac/state samples as JSON lines,
// optionally narrowed to one UAV (its entry, and the links it sends or receives) or to one
// field (a dotted path such as metrics.episode_coverage); --events adds the isac/episode
// events, --agents the agents' isac/agent_status samples (what each serves, or why it
// refuses: {"agent_status": {...}} lines), --mode the twins' isac/twin_mode samples
// ({"twin_mode": {...}} lines: running, paused, stopping, and "gone" when a twin's
// participant left without stopping). Loopback-only like every isac participant; --statistics (or Fast DDS's own
// FASTDDS_STATISTICS variable) turns on the statistics DataWriters for Fast DDS Monitor.
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "services/cli/args.hpp"
#include "services/cli/dds_environment.hpp"
#include "services/dds/health.hpp"
#include "services/dds/json.hpp"
#include "services/dds/participant.hpp"
#include "services/dds/stop_signal.hpp"
#include "tools/isac/commands.hpp"

namespace isac::cli {

namespace {

namespace fdds = eprosima::fastdds::dds;
using RC = eprosima::fastrtps::types::ReturnCode_t;
using nlohmann::json;

// The value at a dotted path ("metrics.episode_coverage", "uavs.2.position"), or null.
json at_path(const json& root, const std::string& path) {
  const json* cur = &root;
  std::stringstream in(path);
  std::string part;
  while (std::getline(in, part, '.')) {
    if (cur->is_object() && cur->contains(part)) {
      cur = &(*cur)[part];
    } else if (cur->is_array() && !part.empty() && part.find_first_not_of("0123456789") == std::string::npos &&
               std::stoul(part) < cur->size()) {
      cur = &(*cur)[std::stoul(part)];
    } else {
      return nullptr;
    }
  }
  return *cur;
}

// Prints the samples; counts lines and signals when `count` is reached.
class Printer {
 public:
  Printer(long uav, std::string field, long count) : uav_(uav), field_(std::move(field)), count_(count) {}

  void state(fdds::DataReader* reader) {
    isac::msg::ScenarioState s;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&s, &info) == RC::RETCODE_OK) {
      if (!info.valid_data) continue;
      json j = dds::to_json(s);
      if (uav_ >= 0) {
        json uavs = json::array(), links = json::array();
        for (const auto& u : j["uavs"]) {
          if (u["id"] == uav_) uavs.push_back(u);
        }
        for (const auto& l : j["links"]) {
          if (l["tx"] == uav_ || l["rx"] == uav_) links.push_back(l);
        }
        j["uavs"] = uavs;
        j["links"] = links;
      }
      if (!field_.empty()) {
        json narrow = {{"run_id", j["run_id"]}, {"episode", j["episode"]}, {"step", j["step"]}};
        narrow[field_] = at_path(j, field_);
        j = std::move(narrow);
      }
      print(j);
    }
  }

  void events(fdds::DataReader* reader) {
    isac::msg::EpisodeEvent e;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&e, &info) == RC::RETCODE_OK) {
      if (info.valid_data) print({{"event", dds::to_json(e)}});
    }
  }

  void agents(fdds::DataReader* reader) {
    isac::msg::AgentStatus s;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&s, &info) == RC::RETCODE_OK) {
      if (info.valid_data) print({{"agent_status", dds::to_json(s)}});
    }
  }

  void modes(fdds::DataReader* reader) {
    isac::msg::TwinMode m;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == RC::RETCODE_OK) {
      if (info.valid_data) {
        mode_runs_[info.instance_handle] = m.run_id();
        print({{"twin_mode", dds::to_json(m)}});
      } else if (info.instance_state != fdds::ALIVE_INSTANCE_STATE) {
        auto it = mode_runs_.find(info.instance_handle);
        if (it == mode_runs_.end()) continue;
        print({{"twin_mode", {{"run_id", it->second}, {"mode", "gone"}}}});
        mode_runs_.erase(it);
      }
    }
  }

  // Waits until `count` lines were printed or stop() was called.
  void wait() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return stopped_ || (count_ > 0 && printed_ >= count_); });
  }
  void stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stopped_ = true;
    cv_.notify_all();
  }

 private:
  void print(const json& j) {
    std::lock_guard<std::mutex> lock(mu_);
    if (count_ > 0 && printed_ >= count_) return;
    std::fputs((j.dump() + "\n").c_str(), stdout);
    std::fflush(stdout);
    ++printed_;
    cv_.notify_all();
  }

  long uav_;
  std::string field_;
  long count_;
  std::mutex mu_;
  std::condition_variable cv_;
  long printed_ = 0;
  bool stopped_ = false;
  // The run of each isac/twin_mode instance seen (a gone instance comes without data).
  std::map<fdds::InstanceHandle_t, uint64_t> mode_runs_;
};

}  // namespace

int run_monitor(int argc, char** argv, int first) {
  // First, before any DDS thread exists: SIGINT/SIGTERM end the monitor cleanly.
  dds::StopForwarder<Printer> forward;
  dds::StopSignal signals([&forward](int) { forward.stop(); });
  Args args(argc, argv, first, {"--domain", "--uav", "--field", "--count", "--security"},
            {"--events", "--agents", "--mode", "--statistics", "--verbose"});
  dds::ParticipantOptions po;
  po.domain = static_cast<int>(args.integer_or("--domain", 0, 0, dds::kMaxDomainId));
  po.name = "isac-monitor";
  po.statistics = args.has("--statistics");
  const long uav = args.integer_or("--uav", -1, 0, 1000000);
  const std::string field = args.text_or("--field", "");
  const long count = args.integer_or("--count", 0, 0, 1000000000);
  const bool events = args.has("--events");
  const bool agents = args.has("--agents");
  const bool modes = args.has("--mode");
  const bool verbose = args.has("--verbose");
  const std::string security = args.text_or("--security", "");
  args.finish();
  dds::set_log_identity("isac monitor", verbose);
  // The deployment's DDS settings (ISAC_DDS_*, ROS_DISCOVERY_SERVER) and DDS Security from the
  // identity folder (or $ISAC_DDS_SECURITY); a bad value or a missing file is named.
  po.settings = dds_settings_from_environment(security);
  Printer printer(uav, field, count);
  dds::DdsHealth health;
  dds::CountingReaderListener state_listener(health, "isac/state reader",
                                             [&](fdds::DataReader* r) { printer.state(r); });
  dds::CountingReaderListener event_listener(health, "isac/episode reader",
                                             [&](fdds::DataReader* r) { printer.events(r); });
  dds::CountingReaderListener agent_listener(health, "isac/agent_status reader",
                                             [&](fdds::DataReader* r) { printer.agents(r); });
  dds::CountingReaderListener mode_listener(health, "isac/twin_mode reader",
                                            [&](fdds::DataReader* r) { printer.modes(r); });
  {
    dds::Participant participant(po);
    participant.reader(dds::Channel::kState, &state_listener);
    if (events) participant.reader(dds::Channel::kEpisode, &event_listener);
    if (agents) participant.reader(dds::Channel::kAgentStatus, &agent_listener);
    if (modes) participant.reader(dds::Channel::kTwinMode, &mode_listener);
    dds::StopForwarder<Printer>::Live live(forward, printer);
    printer.wait();
  }
  const uint64_t faults = health.incompatible_qos + health.samples_rejected;
  if (faults > 0) dds::log_line(std::to_string(faults) + " DDS fault(s) (incompatible QoS, rejected samples)");
  return 0;
}

}  // namespace isac::cli
