#include "services/cli/args.hpp"

#include <cerrno>
#include <cstdlib>
#include <iostream>

#include "services/sim/json_reader.hpp"

namespace isac::cli {

Args::Args(int argc, char** argv, int first, const std::set<std::string>& options,
           const std::set<std::string>& switches, const std::set<std::string>& repeatable)
    : options_(options), switches_(switches), repeatable_(repeatable) {
  for (const std::string& r : repeatable_) options_.insert(r);
  for (int i = first; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") throw HelpRequested();
  }
  for (int i = first; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      positional_.push_back(a);
      continue;
    }
    const auto eq = a.find('=');
    const std::string flag = a.substr(0, eq);
    const bool is_switch = switches_.count(flag) > 0;
    if (!is_switch && !options_.count(flag)) throw UsageError("unknown option " + flag);
    if (values_.count(flag) && !repeatable_.count(flag)) throw UsageError(flag + " given twice");
    if (is_switch) {
      if (eq != std::string::npos) {
        throw UsageError(flag + " is a switch and takes no value (given \"" + a.substr(eq + 1) + "\")");
      }
      values_[flag] = "";
    } else if (eq != std::string::npos) {
      values_[flag] = a.substr(eq + 1);
    } else if (i + 1 < argc) {
      values_[flag] = argv[++i];
    } else {
      throw UsageError(flag + ": missing value");
    }
    if (repeatable_.count(flag)) repeated_[flag].push_back(values_[flag]);
  }
}

void Args::check_declared(const std::string& flag, bool as_switch) const {
  if (!(as_switch ? switches_ : options_).count(flag)) {
    throw std::logic_error("Args: " + flag + " asked for but not declared as " +
                           (as_switch ? "a switch" : "an option"));
  }
}

std::string Args::text(const std::string& flag) {
  check_declared(flag, false);
  auto it = values_.find(flag);
  if (it == values_.end()) throw UsageError(flag + " is required");
  return it->second;
}

std::string Args::text_or(const std::string& flag, const std::string& fallback) {
  check_declared(flag, false);
  return values_.count(flag) ? values_.at(flag) : fallback;
}

long Args::integer_or(const std::string& flag, long fallback, long min, long max) {
  check_declared(flag, false);
  if (!values_.count(flag)) return fallback;
  const std::string v = values_.at(flag);
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || x < min || x > max) {
    throw UsageError(flag + " = \"" + v + "\": expected an integer in [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return x;
}

std::vector<std::string> Args::texts(const std::string& flag) {
  check_declared(flag, false);
  if (!repeatable_.count(flag))
    throw std::logic_error("Args: " + flag + " asked for as repeatable but not declared so");
  return repeated_.count(flag) ? repeated_.at(flag) : std::vector<std::string>{};
}

bool Args::has(const std::string& flag) {
  check_declared(flag, true);
  return values_.count(flag) > 0;
}

void Args::finish() const {
  if (!positional_.empty()) throw UsageError("unexpected argument \"" + positional_.front() + "\"");
}

int run_with_exit_codes(const std::string& program, const std::string& usage, const std::function<int()>& body) {
  try {
    return body();
  } catch (const HelpRequested&) {
    std::cout << "usage: " << usage << "\n";
    return 0;
  } catch (const UsageError& e) {
    std::cerr << program << ": " << e.what() << "\nusage: " << usage << "\n";
    return 2;
  } catch (const sim::ConfigError& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace isac::cli
