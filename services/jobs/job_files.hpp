// The job runner's file helpers: reading a child's files, the tail of its log for a failure's
// message, appending to a log, and writing a file through a temporary and a rename.
#pragma once

#include <filesystem>
#include <string>

namespace isac::jobs {

// The whole text of a file ("" when missing).
std::string read_text(const std::filesystem::path& path);

// The last 12 non-empty lines of a log (at most 4000 characters), for a failure's message.
std::string log_tail(const std::filesystem::path& path);

// Appends one line to a log.
void append_line(const std::filesystem::path& path, const std::string& line);

// Writes `text` to `path` through a temporary file and a rename (a crash leaves the old or the
// new); throws std::runtime_error naming the file when it cannot be written.
void write_file(const std::filesystem::path& path, const std::string& text);

}  // namespace isac::jobs
