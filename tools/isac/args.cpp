#include "args.hpp"

#include <cerrno>
#include <cstdlib>
#include <iostream>

#include "sim/json_reader.hpp"

namespace isac::cli {

Args::Args(int argc, char** argv, int first, const std::set<std::string>& switches) {
  for (int i = first; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      positional_.push_back(a);
      continue;
    }
    const auto eq = a.find('=');
    if (eq != std::string::npos) {
      values_[a.substr(0, eq)] = a.substr(eq + 1);
    } else if (switches.count(a)) {
      values_[a] = "";
    } else if (i + 1 < argc) {
      values_[a] = argv[++i];
    } else {
      throw UsageError(a + ": missing value");
    }
  }
}

std::string Args::text(const std::string& flag) {
  auto it = values_.find(flag);
  if (it == values_.end()) throw UsageError(flag + " is required");
  used_.insert(flag);
  return it->second;
}

std::string Args::text_or(const std::string& flag, const std::string& fallback) {
  return values_.count(flag) ? text(flag) : fallback;
}

long Args::integer_or(const std::string& flag, long fallback, long min, long max) {
  if (!values_.count(flag)) return fallback;
  const std::string v = text(flag);
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || x < min || x > max) {
    throw UsageError(flag + " = \"" + v + "\": expected an integer in [" + std::to_string(min) + ", " +
                     std::to_string(max) + "]");
  }
  return x;
}

bool Args::has(const std::string& flag) {
  if (!values_.count(flag)) return false;
  used_.insert(flag);
  return true;
}

void Args::finish() const {
  for (const auto& [flag, value] : values_) {
    if (!used_.count(flag)) throw UsageError("unknown option " + flag);
  }
  if (!positional_.empty()) throw UsageError("unexpected argument \"" + positional_.front() + "\"");
}

int run_with_exit_codes(const std::string& program, const std::string& usage, const std::function<int()>& body) {
  try {
    return body();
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
