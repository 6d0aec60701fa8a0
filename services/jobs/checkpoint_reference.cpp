#include "services/jobs/checkpoint_reference.hpp"

#include <algorithm>
#include <system_error>

#include "services/sim/json_reader.hpp"

namespace isac::jobs {

namespace fs = std::filesystem;

namespace {

// `p` absolute and normalised, following the links that exist (empty on an error).
fs::path real_path(const fs::path& p) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(p, ec);
  if (ec) return {};
  const fs::path real = fs::weakly_canonical(absolute, ec);
  return ec ? fs::path() : real;
}

// Whether `path` lies below `root` (both normalised).
bool below(const fs::path& path, const fs::path& root) {
  auto r = root.begin(), p = path.begin();
  for (; r != root.end(); ++r, ++p) {
    if (r->empty()) continue;  // a trailing separator
    if (p == path.end() || *p != *r) return false;
  }
  return p != path.end();
}

}  // namespace

std::string resolve_checkpoint_reference(const std::string& reference, const std::vector<fs::path>& model_folders,
                                         const fs::path& data_dir) {
  const std::string expected =
      ": expected one of random, greedy, lawnmower, lanes, cluster_hunter, a checkpoint id of GET /api/v1/checkpoints "
      "(jobs/<id>, models/<file>, data/<file>) or a checkpoint file in the models or the data folder";
  const std::string quoted = "policy = \"" + reference.substr(0, 200) + "\"";
  if (reference.find('\0') != std::string::npos) throw sim::ConfigError("policy = (a text with a NUL byte)" + expected);
  for (const fs::path& part : fs::path(reference)) {
    if (part == "..") throw sim::ConfigError(quoted + expected + " (no ..)");
  }
  const fs::path models = model_folders.empty() ? fs::path("models") : model_folders.front();
  fs::path file = reference;
  if (reference.rfind("jobs/", 0) == 0 && reference.find('/', 5) == std::string::npos) {
    file = data_dir / "jobs" / reference.substr(5) / "run" / "checkpoint.pt";
  } else if (reference.rfind("models/", 0) == 0) {
    file = models / reference.substr(7);
  } else if (reference.rfind("data/", 0) == 0) {
    file = data_dir / reference.substr(5);
  }
  const fs::path real = real_path(file);
  if (real.empty()) throw sim::ConfigError(quoted + expected);
  std::vector<fs::path> folders = model_folders;
  folders.push_back(data_dir);
  std::string names;
  bool inside = false;
  for (const fs::path& folder : folders) {
    const fs::path root = real_path(folder);
    names += (names.empty() ? "" : ", ") + folder.string();
    inside = inside || (!root.empty() && below(real, root));
  }
  if (!inside) {
    throw sim::ConfigError(quoted + expected + " (" + real.string() + " lies outside the allowed folders: " + names +
                           ")");
  }
  std::error_code ec;
  if (!fs::is_regular_file(real, ec))
    throw sim::ConfigError(quoted + expected + " (no such file: " + real.string() + ")");
  return real.string();
}

}  // namespace isac::jobs
