// The CPU-list options (services/cli/cpu_option.hpp): absent gives an empty list, a list is
// parsed, and a bad one or one naming a CPU this process may not run on is a UsageError naming
// the option, its value and the reason.
#include "services/cli/cpu_option.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

using isac::cli::Args;
using isac::cli::UsageError;

// The --cpus option of `words` ("prog" first), or the UsageError's message as `error`.
isac::process::CpuList cpus_of(std::vector<std::string> words, std::string* error = nullptr) {
  words.insert(words.begin(), "prog");
  std::vector<char*> argv;
  for (auto& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  Args args(static_cast<int>(words.size()), argv.data(), 1, {"--cpus"}, {});
  try {
    return isac::cli::cpu_option(args, "--cpus");
  } catch (const UsageError& e) {
    if (error) *error = e.what();
  }
  return {};
}

TEST(CpuOption, AbsentIsEmptyAndAListIsParsed) {
  EXPECT_TRUE(cpus_of({}).empty());
  const isac::process::CpuList allowed = isac::process::thread_cpus();
  ASSERT_FALSE(allowed.empty());
  EXPECT_EQ(cpus_of({"--cpus", isac::process::cpu_list_text(allowed)}), allowed);
}

TEST(CpuOption, BadListsNameTheOptionTheValueAndTheReason) {
  std::string error;
  cpus_of({"--cpus", "1023"}, &error);
  EXPECT_EQ(error, "--cpus = 1023: CPU 1023 is not one this process may run on (allowed: " +
                       isac::process::cpu_list_text(isac::process::thread_cpus()) + ")");
  cpus_of({"--cpus=2-1"}, &error);
  EXPECT_EQ(error, "--cpus = 2-1: CPU list \"2-1\": range \"2-1\" ends before it starts");
}

}  // namespace
