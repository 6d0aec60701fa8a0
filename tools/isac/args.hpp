// Args: strict `--flag value` parsing for the isac subcommands. Unknown flags, missing
// values and out-of-range numbers fail with a message naming the flag and what it accepts.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace isac::cli {

// A usage error; main prints it with the subcommand's usage and exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Args {
 public:
  // Parses argv[first..argc); `switches` are flags that take no value (e.g. "--json").
  Args(int argc, char** argv, int first, const std::set<std::string>& switches);
  // Value of a required flag.
  std::string text(const std::string& flag);
  // Value of an optional flag, or `fallback`.
  std::string text_or(const std::string& flag, const std::string& fallback);
  // Integer value in [min, max], or `fallback` when absent.
  long integer_or(const std::string& flag, long fallback, long min, long max);
  // Whether a switch was given.
  bool has(const std::string& flag);
  // Rejects flags that no accessor asked for.
  void finish() const;
  // Positional arguments, in order.
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  std::set<std::string> used_;
};

// Runs a program's body and maps what it throws to the project's exit codes, printing the
// reason after `program`: UsageError -> 2 (with `usage`), sim::ConfigError -> 1, any other
// std::exception -> 1 ("error: ..."). Returns the body's own code otherwise.
int run_with_exit_codes(const std::string& program, const std::string& usage, const std::function<int()>& body);

}  // namespace isac::cli
