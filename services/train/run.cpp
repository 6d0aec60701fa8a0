// The logged, checkpointed run behind `isac train` (no Torch). A run folder is owned by one
// process: run_training holds an exclusive flock on DIR/.lock for the run's life (the kernel
// releases it on any exit, SIGKILL included), so a second `--resume DIR`, or a second `--out
// DIR` racing to create the run, refuses before touching any run file, naming the holder.
// In a data-parallel run only rank 0 takes the lock and writes; it sends the run's start (the
// config and a checkpoint of the starting state, or why it could not start) to the other
// ranks, which train from it and write nothing.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <sys/file.h>

#include "services/sim/json_reader.hpp"
#include "services/train/trainer.hpp"

namespace isac::train {

namespace fs = std::filesystem;

std::string checkpoint_path(const std::string& out_dir) { return (fs::path(out_dir) / "checkpoint.pt").string(); }

namespace {

// Keeps the header and the rows of epochs <= `epoch` (rows a killed run logged after its
// last checkpoint are played again on resume).
void truncate_log(const fs::path& path, int epoch, bool csv) {
  if (!fs::exists(path)) return;
  std::ifstream in(path);
  std::ostringstream kept;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    int e = 0;
    if (csv) {
      if (first) {
        kept << line << "\n";
        first = false;
        continue;
      }
      e = std::atoi(line.c_str());
    } else {
      try {
        e = sim::parse_json_text(line, "log line").at("epoch").get<int>();
      } catch (const std::exception&) {
        continue;  // a line cut by the kill
      }
    }
    if (e >= 1 && e <= epoch) kept << line << "\n";
  }
  in.close();
  const fs::path tmp = path.string() + ".tmp";
  std::ofstream(tmp) << kept.str();
  fs::rename(tmp, path);
}

// "pid 123 on host h: isac train --out runs/a": who this process is, for the lock file.
std::string holder_text() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "?");
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string command((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!command.empty() && command.back() == '\0') command.pop_back();
  for (char& c : command) c = c == '\0' ? ' ' : c;
  return "pid " + std::to_string(getpid()) + " on host " + host + ": " + command;
}

// The exclusive lock on a run folder, held while it lives.
class RunLock {
 public:
  // Creates `dir` when needed and locks dir/.lock, writing holder_text() into it; throws
  // std::runtime_error naming the folder and the holder when another process has it.
  explicit RunLock(const fs::path& dir) {
    fs::create_directories(dir);
    const fs::path path = dir / ".lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error(path.string() + ": cannot open the run lock: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      ::close(fd_);
      if (error != EWOULDBLOCK) {
        throw std::runtime_error(path.string() + ": cannot lock the run folder: " + std::strerror(error));
      }
      throw std::runtime_error("\"" + dir.string() + "\" is in use by another run (" + holder_of(path) +
                               "); wait for it to end or stop it");
    }
    const std::string text = holder_text() + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
      // The lock holds without the note; only a refused process's message is less precise.
    }
  }
  ~RunLock() { ::close(fd_); }
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  // The holder's note; it writes it right after locking, so an empty file is waited for briefly.
  static std::string holder_of(const fs::path& path) {
    for (int attempt = 0; attempt < 50; ++attempt) {
      std::ifstream in(path);
      std::string line;
      if (std::getline(in, line) && !line.empty()) return line;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return "holder unknown: it wrote no pid into " + path.string();
  }

  int fd_ = -1;
};

}  // namespace

namespace {

// A file of this process in the temporary folder, removed when this goes.
class TempFile {
 public:
  explicit TempFile(const std::string& tag)
      : path_(fs::temp_directory_path() / ("isac-" + tag + "-" + std::to_string(getpid()) + ".pt")) {}
  ~TempFile() {
    std::error_code ignored;
    fs::remove(path_, ignored);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// The scenario document of a trainer with its train and policy sections in force.
nlohmann::json config_document(const sim::Config& config) {
  nlohmann::json document = config.source;
  document["train"] = config.train;
  document["policy"] = config.policy;
  return document;
}

// Rank 0's start message: a JSON line ({"config": ...} or {"error": "..."}), then the
// checkpoint's bytes.
void send_start(Collective& collective, const nlohmann::json& head, const std::string& checkpoint_bytes) {
  std::string message = head.dump() + "\n" + checkpoint_bytes;
  collective.broadcast(message);
}

// A rank other than 0: waits for rank 0's start, trains from it, writes nothing.
int follow_run(const RunOptions& o) {
  std::string message;
  o.collective->broadcast(message);
  const size_t newline = message.find('\n');
  const nlohmann::json head = sim::parse_json_text(message.substr(0, newline), "rank 0's start");
  const std::string who = "rank " + std::to_string(o.collective->rank());
  if (head.contains("error")) {
    throw std::runtime_error(who + ": rank 0 could not start the run: " + head.at("error").get<std::string>());
  }
  if (o.on_config) o.on_config(sim::parse_config(head.at("config")));
  std::unique_ptr<Trainer> trainer;
  {
    const TempFile start("start-rank" + std::to_string(o.collective->rank()));
    std::ofstream(start.path(), std::ios::binary) << message.substr(newline + 1);
    trainer = Trainer::resume(start.path().string(), o.collective);
  }
  int run = 0;
  while (trainer->epoch() < trainer->target_epochs()) {
    trainer->run_epoch();
    ++run;
  }
  return run;
}

// Locks the run folder and builds (or resumes) the run's trainer, writing the new run's files.
void start_run(const RunOptions& o, std::unique_ptr<RunLock>& lock, std::unique_ptr<Trainer>& trainer) {
  const fs::path dir(o.out_dir);
  const std::string ckpt = checkpoint_path(o.out_dir);
  // A folder to resume must exist (Trainer::resume names the missing checkpoint otherwise).
  if (!o.resume || fs::is_directory(dir)) lock = std::make_unique<RunLock>(dir);
  if (o.resume) {
    trainer = Trainer::resume(ckpt, o.collective);
    truncate_log(dir / "log.csv", trainer->epoch(), true);
    truncate_log(dir / "log.jsonl", trainer->epoch(), false);
  } else {
    if (fs::exists(ckpt)) {
      throw std::runtime_error("\"" + o.out_dir + "\" already holds a run; use --resume " + o.out_dir +
                               " or another --out");
    }
    const sim::Config config = sim::load_config(o.config_path);
    parse_train_config(config, o.config_path);  // errors name the file
    trainer = std::make_unique<Trainer>(config, o.seed, o.collective);
    std::ofstream(dir / "config.json") << config.source.dump(2) << "\n";
    std::ofstream(dir / "log.csv") << epoch_stats_csv_header() << "\n";
    std::ofstream(dir / "log.jsonl");
  }
  if (o.epochs > 0) trainer->set_target_epochs(o.epochs);
  if (!o.resume) trainer->save_checkpoint(ckpt);  // epoch 0, so that --resume works at once
}

}  // namespace

void refuse_run(Collective& collective, const std::string& why) { send_start(collective, {{"error", why}}, ""); }

int run_training(const RunOptions& o) {
  const bool distributed = o.collective != nullptr && o.collective->world_size() > 1;
  if (distributed && o.collective->rank() != 0) return follow_run(o);
  const fs::path dir(o.out_dir);
  const std::string ckpt = checkpoint_path(o.out_dir);
  std::unique_ptr<RunLock> lock;
  std::unique_ptr<Trainer> trainer;
  try {
    start_run(o, lock, trainer);
  } catch (const std::exception& e) {
    if (distributed) refuse_run(*o.collective, e.what());
    throw;
  }
  if (distributed) {
    const TempFile start("start-rank0");
    trainer->save_checkpoint(start.path().string());
    std::ifstream in(start.path(), std::ios::binary);
    send_start(*o.collective, {{"config", config_document(trainer->config())}},
               std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()));
  }
  std::ofstream csv(dir / "log.csv", std::ios::app), jsonl(dir / "log.jsonl", std::ios::app);
  int run = 0;
  double seconds = 0;
  while (trainer->epoch() < trainer->target_epochs()) {
    const EpochStats s = trainer->run_epoch();
    ++run;
    seconds += s.seconds;
    csv << epoch_stats_csv_row(s) << "\n" << std::flush;
    jsonl << epoch_stats_json(s).dump() << "\n" << std::flush;
    trainer->save_checkpoint(ckpt);
    if (o.on_epoch) {
      o.on_epoch(s, trainer->target_epochs(), seconds / run * (trainer->target_epochs() - trainer->epoch()));
    }
  }
  return run;
}

}  // namespace isac::train
