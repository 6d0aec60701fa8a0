// Args: strict command-line parsing shared by every executable (isac and its subcommands,
// isac-twin, isac-agent, the benchmarks). Each program declares its options (which take a
// value) and switches (which take none) up front; then
//   - `--help` or `-h` anywhere prints the usage and exits 0 (HelpRequested);
//   - an undeclared flag is "unknown option --x"; a declared one without its value is
//     "--x: missing value"; a switch given a value (`--json=false`) and a flag given twice
//     are errors, never silently resolved;
//   - numbers out of range name the flag and the range.
// run_with_exit_codes maps all of these (and config errors) to the project's exit codes.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace isac::cli {

// A usage error; run_with_exit_codes prints it with the program's usage and exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Thrown when the command line asks for help; run_with_exit_codes prints the usage, exits 0.
class HelpRequested : public std::exception {
 public:
  const char* what() const noexcept override { return "help requested"; }
};

class Args {
 public:
  // Parses argv[first..argc). `options` take a value (`--x v` or `--x=v`); `switches` take
  // none; the options in `repeatable` may be given more than once (read with texts()).
  // Throws HelpRequested or UsageError as the header says.
  Args(int argc, char** argv, int first, const std::set<std::string>& options,
       const std::set<std::string>& switches = {}, const std::set<std::string>& repeatable = {});
  // Value of a required option.
  std::string text(const std::string& flag);
  // Value of an optional option, or `fallback`.
  std::string text_or(const std::string& flag, const std::string& fallback);
  // Integer value in [min, max], or `fallback` when absent.
  long integer_or(const std::string& flag, long fallback, long min, long max);
  // Every value of a repeatable option, in the order given (none when absent).
  std::vector<std::string> texts(const std::string& flag);
  // Whether a switch was given.
  bool has(const std::string& flag);
  // Rejects positional arguments (every program here takes flags only).
  void finish() const;
  // Positional arguments, in order.
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  // Throws std::logic_error when the program asks for a flag it did not declare.
  void check_declared(const std::string& flag, bool as_switch) const;

  std::set<std::string> options_, switches_, repeatable_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> repeated_;
  std::vector<std::string> positional_;
};

// The value of optional option `flag` passed through `parse` (a function of the text that
// throws std::invalid_argument saying what is wrong), or `fallback` when it is absent; a bad
// value is a UsageError "FLAG = VALUE: reason" (isac-twin --api-cpus: process::allowed_cpu_list).
template <typename Parse>
auto parsed_or(Args& args, const std::string& flag, decltype(std::declval<Parse&>()(std::string())) fallback,
               Parse&& parse) -> decltype(fallback) {
  const std::string text = args.text_or(flag, "");
  if (text.empty()) return fallback;
  try {
    return parse(text);
  } catch (const std::invalid_argument& e) {
    throw UsageError(flag + " = " + text + ": " + e.what());
  }
}

// Runs a program's body and maps what it throws to the project's exit codes, printing the
// reason after `program`: HelpRequested -> 0 (usage on stdout), UsageError -> 2 (with
// `usage`), sim::ConfigError -> 1, any other std::exception -> 1 ("error: ..."). Returns the
// body's own code otherwise.
int run_with_exit_codes(const std::string& program, const std::string& usage, const std::function<int()>& body);

}  // namespace isac::cli
