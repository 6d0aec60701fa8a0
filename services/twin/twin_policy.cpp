#include "services/twin/twin_policy.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <sys/wait.h>

#include "services/digest/sha256.hpp"
#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

extern char** environ;

namespace isac::twin {

namespace fs = std::filesystem;

namespace {

// The exit status and standard output of `argv` run as a child (stderr kept apart in `err`).
struct ChildOutput {
  int exit_code = -1;
  std::string out, err;
};

// Reads all of `fd` (then closes it).
std::string read_all(int fd) {
  std::string text;
  char block[4096];
  for (;;) {
    const ssize_t n = ::read(fd, block, sizeof block);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(block, static_cast<size_t>(n));
  }
  ::close(fd);
  return text;
}

// Runs `argv` to its end; throws std::runtime_error when it cannot be started.
ChildOutput run_child(const std::vector<std::string>& argv) {
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) throw std::runtime_error("cannot make a pipe for " + argv[0]);
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    throw std::runtime_error("cannot make a pipe for " + argv[0]);
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  ChildOutput result;
  // stderr is small (an error line): read stdout first, then stderr.
  result.out = read_all(out_pipe[0]);
  result.err = read_all(err_pipe[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

// Whether `path` (absolute, normalised) lies inside folder `root` (absolute, normalised).
bool inside(const fs::path& path, const fs::path& root) {
  auto r = root.begin(), p = path.begin();
  for (; r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *r) return false;
  }
  return p != path.end();
}

// `p` made absolute and normalised, following the links that exist.
fs::path normalised(const fs::path& p) { return fs::weakly_canonical(fs::absolute(p)); }

// UTC ISO 8601 of a file time.
std::string utc_text(fs::file_time_type t) {
  const auto system = std::chrono::time_point_cast<std::chrono::seconds>(t - fs::file_time_type::clock::now() +
                                                                         std::chrono::system_clock::now());
  const std::time_t seconds = std::chrono::system_clock::to_time_t(system);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

// The training job id of "jobs/<id>/run/checkpoint.pt" relative to the data folder.
std::optional<int64_t> job_of(const fs::path& relative) {
  std::vector<std::string> parts;
  for (const auto& part : relative) parts.push_back(part.string());
  if (parts.size() != 4 || parts[0] != "jobs" || parts[2] != "run" || parts[3] != "checkpoint.pt") return std::nullopt;
  if (parts[1].empty() || parts[1].size() > 18 || parts[1].find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  return std::stoll(parts[1]);
}

}  // namespace

TwinPolicy::TwinPolicy(TwinApi& api, TwinPolicyOptions options) : api_(api), options_(std::move(options)) {}

std::string TwinPolicy::id_of(const fs::path& file) const {
  const fs::path f = normalised(file);
  const fs::path models = normalised(options_.models_dir), data = normalised(options_.data_dir);
  if (inside(f, models)) return "models/" + f.lexically_relative(models).generic_string();
  const fs::path relative = f.lexically_relative(data);
  if (const auto job = job_of(relative)) return "jobs/" + std::to_string(*job);
  return "data/" + relative.generic_string();
}

fs::path TwinPolicy::resolve(const std::string& reference) const {
  const fs::path models = normalised(options_.models_dir), data = normalised(options_.data_dir);
  fs::path file;
  if (reference.rfind("jobs/", 0) == 0 && reference.find('/', 5) == std::string::npos) {
    file = data / "jobs" / reference.substr(5) / "run" / "checkpoint.pt";
  } else if (reference.rfind("models/", 0) == 0) {
    file = models / reference.substr(7);
  } else if (reference.rfind("data/", 0) == 0) {
    file = data / reference.substr(5);
  } else {
    file = reference;
  }
  const fs::path f = normalised(file);
  if (!inside(f, models) && !inside(f, data)) {
    throw sim::ConfigError("checkpoint = \"" + reference.substr(0, 200) +
                           "\": expected a checkpoint inside the models folder (" + models.string() +
                           ") or the data folder (" + data.string() + ")");
  }
  std::error_code ec;
  if (!fs::is_regular_file(f, ec)) throw std::out_of_range("no checkpoint " + reference + " (" + f.string() + ")");
  return f;
}

std::string TwinPolicy::sha256_of(const fs::path& file) const {
  std::error_code ec;
  const uintmax_t size = fs::file_size(file, ec);
  const int64_t mtime = fs::last_write_time(file, ec).time_since_epoch().count();
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = digests_.find(file.string());
    if (it != digests_.end() && std::get<0>(it->second) == size && std::get<1>(it->second) == mtime) {
      return std::get<2>(it->second);
    }
  }
  const std::string digest = digest::sha256_file_hex(file.string());
  std::lock_guard<std::mutex> lock(mu_);
  digests_[file.string()] = {size, mtime, digest};
  return digest;
}

std::vector<api::CheckpointInfo> TwinPolicy::checkpoints() const {
  std::vector<api::CheckpointInfo> list;
  const auto active = api_.active_policy();
  for (const fs::path& root : {options_.models_dir, options_.data_dir}) {
    std::error_code ec;
    if (!fs::is_directory(root, ec)) continue;
    for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (!it->is_regular_file(ec) || it->path().extension() != ".pt") continue;
      // A link whose target lies outside the allowed folders is not listed (nor its size or digest).
      const fs::path real = normalised(it->path());
      if (!inside(real, normalised(options_.models_dir)) && !inside(real, normalised(options_.data_dir))) continue;
      api::CheckpointInfo c;
      c.path = real.string();
      c.id = id_of(it->path());
      c.bytes = it->file_size(ec);
      c.modified = utc_text(it->last_write_time(ec));
      try {
        c.sha256 = sha256_of(it->path());
      } catch (const std::exception&) {
        continue;  // gone or unreadable since it was listed
      }
      if (c.id.rfind("jobs/", 0) == 0) c.job_id = std::stoll(c.id.substr(5));
      c.active = active && active->name == c.id && active->sha256 == c.sha256;
      list.push_back(std::move(c));
    }
  }
  return list;
}

std::variant<api::PolicyActivation, api::Refusal> TwinPolicy::activate(const std::string& reference) {
  const fs::path file = resolve(reference);
  if (options_.isac_program.empty()) {
    return api::Refusal{"cannot inspect checkpoints: no isac program found (set ISAC_BIN)"};
  }
  const ChildOutput inspected = run_child({options_.isac_program, "checkpoint", file.string(), "--json"});
  if (inspected.exit_code != 0) {
    std::string why = inspected.err;
    while (!why.empty() && (why.back() == '\n' || why.back() == '\r')) why.pop_back();
    return api::Refusal{"not a usable checkpoint: " + (why.empty() ? "isac checkpoint failed" : why)};
  }
  nlohmann::json info;
  try {
    info = sim::parse_json_text(inspected.out, "isac checkpoint --json");
  } catch (const std::exception&) {
    return api::Refusal{"isac checkpoint gave no JSON for " + file.string()};
  }
  const sim::Model model = sim::make_model(sim::parse_config(api_.scenario()));
  std::string misfit;
  const auto compare = [&](const char* field, int scenario) {
    const int stored = info.at("policy").value(field, -1);
    if (stored == scenario) return;
    misfit += (misfit.empty() ? "" : "; ") + std::string("policy.") + field + " = " + std::to_string(stored) +
              ": the scenario has " + std::to_string(scenario);
  };
  compare("obs_size", model.obs_size);
  compare("message_size", model.message_size);
  compare("num_powers", model.num_powers);
  if (!misfit.empty()) return api::Refusal{"checkpoint " + reference + " does not fit the scenario: " + misfit};
  std::shared_ptr<PolicyCheckpoint> checkpoint = read_checkpoint(file);
  if (!checkpoint) return api::Refusal{"cannot read " + file.string()};
  const std::string sha = checkpoint->sha256, name = checkpoint->name;
  // Recorded first: the offer goes out only once the store has it.
  const api::TwinStatus now = api_.status();
  api::PolicyActivation activation{name, sha, now.run_id, static_cast<uint32_t>(now.episode + 1)};
  if (recorder_) recorder_(activation, file.string());
  const auto offered = api_.offer_policy(std::move(checkpoint));
  if (!offered) return api::Refusal{"no run is live to play it"};
  activation.run_id = offered->first;
  activation.from_episode = offered->second;
  return activation;
}

std::shared_ptr<PolicyCheckpoint> TwinPolicy::read_checkpoint(const fs::path& file) const {
  auto checkpoint = std::make_shared<PolicyCheckpoint>();
  checkpoint->name = id_of(file);
  std::ifstream in(file, std::ios::binary);
  if (!in) return nullptr;
  checkpoint->bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) return nullptr;
  checkpoint->sha256 = digest::sha256_hex(std::span<const uint8_t>(checkpoint->bytes.data(), checkpoint->bytes.size()));
  return checkpoint;
}

void TwinPolicy::set_recorder(std::function<void(const api::PolicyActivation&, const std::string&)> recorder) {
  recorder_ = std::move(recorder);
}

std::shared_ptr<const PolicyCheckpoint> TwinPolicy::reload(const std::string& reference, const std::string& sha256,
                                                           std::string& why) const {
  fs::path file;
  try {
    file = resolve(reference);
  } catch (const std::exception& e) {
    why = e.what();
    return nullptr;
  }
  std::shared_ptr<PolicyCheckpoint> checkpoint = read_checkpoint(file);
  if (!checkpoint) {
    why = "cannot read " + file.string();
    return nullptr;
  }
  if (checkpoint->sha256 != sha256) {
    why = file.string() + " changed since it was activated (SHA-256 " + checkpoint->sha256.substr(0, 12) + ", was " +
          sha256.substr(0, 12) + ")";
    return nullptr;
  }
  return checkpoint;
}

}  // namespace isac::twin
