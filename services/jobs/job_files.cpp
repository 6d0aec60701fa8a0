#include "services/jobs/job_files.hpp"

#include <deque>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace isac::jobs {

namespace fs = std::filesystem;

namespace {

// Lines of a failed child's log kept as the job's error.
constexpr size_t kErrorTailLines = 12;
// Most characters of that error.
constexpr size_t kErrorTailChars = 4000;

}  // namespace

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string log_tail(const fs::path& path) {
  std::deque<std::string> lines;
  std::istringstream in(read_text(path));
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    lines.push_back(line);
    if (lines.size() > kErrorTailLines) lines.pop_front();
  }
  std::string tail;
  for (const std::string& line : lines) tail += (tail.empty() ? "" : "\n") + line;
  if (tail.size() > kErrorTailChars) tail = tail.substr(tail.size() - kErrorTailChars);
  return tail;
}

void append_line(const fs::path& path, const std::string& line) { std::ofstream(path, std::ios::app) << line << "\n"; }

void write_file(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  fs::rename(tmp, path);
}

}  // namespace isac::jobs
