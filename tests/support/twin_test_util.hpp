// Helpers of the twin tests: child processes (isac-twin, isac-agent) with their output in
// files, random DDS domains, scenario variants written to temp files, and a probe that
// subscribes to isac/state in the test process (loopback transport, like every participant).
#pragma once

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "agents/scripted/swarm_runner.hpp"
#include "isac_idl/isac.h"
#include "services/dds/health.hpp"
#include "services/dds/participant.hpp"
#include "services/process/spawn.hpp"
#include "services/sim/config.hpp"
#include "services/sim/episode_stats.hpp"

namespace isac::twin::testing {

// Path of the shipped paper scenario.
inline std::string paper_config_path() { return std::string(ISAC_CONFIG_DIR) + "/paper.json"; }

// A DDS domain id that no other process on this machine holds (reserved until this test
// process exits; see isac::process::reserve_dds_domain).
inline int random_domain() { return process::reserve_dds_domain(1, 200); }

// Two distinct random domains.
inline std::pair<int, int> two_random_domains() { return {random_domain(), random_domain()}; }

// A unique path in the test temp folder. The pid alone repeats (pids wrap at pid_max, 32768
// here, and earlier tests' folders stay in TempDir: a twin's --data folder reused that way held
// an earlier process's run), so a random tag drawn once per process is part of the name.
inline std::string temp_path(const std::string& stem) {
  static int counter = 0;
  static const std::string process_tag = [] {
    std::random_device device;
    std::ostringstream tag;
    tag << std::hex << device() << device();
    return tag.str();
  }();
  return ::testing::TempDir() + "/" + stem + "_" + std::to_string(getpid()) + "_" + process_tag + "_" +
         std::to_string(++counter);
}

// Writes the paper scenario with `patch` merged into it (JSON merge patch); returns its path.
inline std::string write_config(const nlohmann::json& patch) {
  nlohmann::json doc;
  std::ifstream(paper_config_path()) >> doc;
  doc.merge_patch(patch);
  const std::string path = temp_path("config") + ".json";
  std::ofstream(path) << doc.dump(2);
  return path;
}

// Reads a whole file ("" when missing).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A child process with stdout and stderr in files; killed (SIGKILL) if still alive at destruction.
class Process {
 public:
  Process(const std::string& exe, const std::vector<std::string>& args, const std::string& name)
      : out_path_(temp_path(name) + ".out"), err_path_(out_path_ + ".err") {
    pid_ = process::spawn_process(exe, args, out_path_, err_path_, /*append=*/false);
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  // Sends a signal. SIGINT and SIGTERM wait (60 s at most) until the program has blocked them
  // for its dds::StopSignal thread: a program still loading its libraries (LibTorch takes
  // seconds on a loaded machine) would otherwise die of the signal instead of stopping cleanly.
  void kill(int sig) const {
    if (sig == SIGINT || sig == SIGTERM) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (!blocks(sig) && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    ::kill(pid_, sig);
  }
  // Its process id.
  pid_t pid() const { return pid_; }
  // Waits up to `timeout` for the exit; returns the exit code (128 + signal when killed),
  // or -1 on timeout (the process is then killed).
  int wait(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (!exited_) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (std::chrono::steady_clock::now() > until) {
        ::kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        exited_ = true;
        code_ = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return code_;
  }
  // Whether the process blocks `sig` in its main thread (the SigBlk mask of /proc/PID/status).
  bool blocks(int sig) const {
    std::ifstream status("/proc/" + std::to_string(pid_) + "/status");
    for (std::string line; std::getline(status, line);) {
      if (line.rfind("SigBlk:", 0) != 0) continue;
      const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
      return (mask >> (sig - 1)) & 1ull;
    }
    return true;  // gone (or unreadable): nothing to wait for
  }
  // What it wrote so far.
  std::string out() const { return read_file(out_path_); }
  std::string err() const { return read_file(err_path_); }

 private:
  std::string out_path_, err_path_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
};

// Starts isac-twin with `args`.
inline std::unique_ptr<Process> start_twin(const std::vector<std::string>& args) {
  return std::make_unique<Process>(ISAC_TWIN_EXE, args, "twin");
}

// Starts isac-agent with `args`.
inline std::unique_ptr<Process> start_agent(const std::vector<std::string>& args) {
  return std::make_unique<Process>(ISAC_AGENT_EXE, args, "agent");
}

// The twin's counters from its stderr line "isac-twin: counters {...}" (null when absent).
inline nlohmann::json twin_counters(const std::string& err) {
  const std::string tag = "isac-twin: counters ";
  const auto at = err.rfind(tag);
  if (at == std::string::npos) return nullptr;
  const auto end = err.find('\n', at);
  return nlohmann::json::parse(err.substr(at + tag.size(), end - at - tag.size()));
}

// Resident memory of process `pid` (VmRSS of /proc/PID/status, kB; -1 when unreadable).
inline long resident_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

// The in-process summary of `episodes` episodes of `policy` (what `isac eval --json` prints).
inline nlohmann::json in_process(const std::string& config_path, const std::string& policy, int episodes,
                                 uint64_t seed) {
  const sim::Model model = sim::make_model(sim::load_config(config_path));
  return sim::summarize_episodes("dds", scripted::run_scripted_episodes(model, policy, episodes, seed));
}

// The twin's JSON summary (its last stdout line; null when absent or malformed).
inline nlohmann::json twin_summary(const std::string& out) {
  std::stringstream in(out);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  try {
    return nlohmann::json::parse(last);
  } catch (const std::exception&) {
    return nullptr;
  }
}

// Subscribes to isac/state in the test process and lets a test wait for a condition on the
// latest sample.
class StateProbe {
 public:
  explicit StateProbe(int domain)
      : listener_(health_, "test isac/state reader", [this](eprosima::fastdds::dds::DataReader* r) { on_data(r); }) {
    dds::ParticipantOptions o;
    o.domain = domain;
    o.name = "isac-test-probe";
    participant_ = std::make_unique<dds::Participant>(o);
    participant_->reader(dds::Channel::kState, &listener_);
  }
  ~StateProbe() { participant_.reset(); }

  // Waits up to `timeout` until `pred(latest state)` holds; false on timeout.
  bool wait_for(const std::function<bool(const isac::msg::ScenarioState&)>& pred, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return have_ && pred(latest_); });
  }

 private:
  void on_data(eprosima::fastdds::dds::DataReader* r) {
    isac::msg::ScenarioState s;
    eprosima::fastdds::dds::SampleInfo info;
    while (r->take_next_sample(&s, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mu_);
      latest_ = s;
      have_ = true;
      cv_.notify_all();
    }
  }

  dds::DdsHealth health_;
  dds::CountingReaderListener listener_;
  std::unique_ptr<dds::Participant> participant_;
  std::mutex mu_;
  std::condition_variable cv_;
  isac::msg::ScenarioState latest_;
  bool have_ = false;
};

// Publishes hand-made actions and messages into a domain from the test process (malformed
// ones, other runs' ones, bursts), as an agent's writers would.
class AnswerPublisher {
 public:
  explicit AnswerPublisher(int domain)
      : action_listener_(health_, "test isac/action writer"),
        message_listener_(health_, "test isac/message writer"),
        batch_listener_(health_, "test isac/answer_batch writer") {
    dds::ParticipantOptions o;
    o.domain = domain;
    o.name = "isac-test-answer-publisher";
    participant_ = std::make_unique<dds::Participant>(o);
    actions_ = participant_->writer(dds::Channel::kAction, &action_listener_);
    messages_ = participant_->writer(dds::Channel::kMessage, &message_listener_);
    batches_ = participant_->writer(dds::Channel::kAnswerBatch, &batch_listener_);
  }
  ~AnswerPublisher() { participant_.reset(); }
  AnswerPublisher(const AnswerPublisher&) = delete;
  AnswerPublisher& operator=(const AnswerPublisher&) = delete;

  // Waits until the twin's readers match both writers; false on timeout.
  bool wait_matched(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (action_listener_.matched() < 1 || message_listener_.matched() < 1) {
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
  }
  // Waits until a --batched twin's reader matches the answer batch writer; false on timeout.
  bool wait_batch_matched(std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (batch_listener_.matched() < 1) {
      if (std::chrono::steady_clock::now() > until) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return true;
  }
  // Writes an answer batch (its agent_key is its instance).
  void batch(const isac::msg::AnswerBatch& b) { batches_->write(const_cast<isac::msg::AnswerBatch*>(&b)); }
  // Writes an action of UAV `uav` (run 0 unless given: stale for the twin when well formed).
  void action(int uav, int move, int power, uint64_t run_id = 0) {
    isac::msg::Action a;
    a.uav_id(uav);
    a.run_id(run_id);
    a.move(move);
    a.power_index(power);
    actions_->write(&a);
  }
  // Writes a message of `sender` with `values`.
  void message(int sender, std::vector<float> values, uint64_t run_id = 0) {
    isac::msg::Message m;
    m.sender(sender);
    m.run_id(run_id);
    m.values(std::move(values));
    messages_->write(&m);
  }
  // Waits until the twin acknowledged everything written.
  void flush() {
    actions_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
    messages_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
    batches_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
  }

 private:
  dds::DdsHealth health_;
  dds::CountingWriterListener action_listener_, message_listener_, batch_listener_;
  std::unique_ptr<dds::Participant> participant_;
  eprosima::fastdds::dds::DataWriter *actions_ = nullptr, *messages_ = nullptr, *batches_ = nullptr;
};

}  // namespace isac::twin::testing
