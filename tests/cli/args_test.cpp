// Every rule of services/cli/args.hpp: options and switches declared up front, --help/-h
// anywhere, unknown options, switches given a value, repeated flags, missing values, integer
// ranges, positional arguments, and the exit codes of run_with_exit_codes.
#include "services/cli/args.hpp"

#include <functional>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/json_reader.hpp"

namespace {

using isac::cli::Args;
using isac::cli::HelpRequested;
using isac::cli::UsageError;

// An argv built from strings ("prog" first), alive as long as the object.
class Argv {
 public:
  explicit Argv(std::vector<std::string> words) : words_(std::move(words)) {
    words_.insert(words_.begin(), "prog");
    for (auto& w : words_) pointers_.push_back(w.data());
    pointers_.push_back(nullptr);
  }
  int argc() const { return static_cast<int>(words_.size()); }
  char** argv() { return pointers_.data(); }

 private:
  std::vector<std::string> words_;
  std::vector<char*> pointers_;
};

// Parses `words` with the options --config and --episodes and the switch --json.
Args parse(std::vector<std::string> words) {
  Argv a(std::move(words));
  return Args(a.argc(), a.argv(), 1, {"--config", "--episodes"}, {"--json"});
}

// The message of the UsageError that parsing `words` throws ("" when none is thrown).
std::string usage_error_of(std::vector<std::string> words) {
  try {
    parse(std::move(words));
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(Args, ReadsOptionsInBothSpellingsAndSwitches) {
  Args args = parse({"--config", "a.json", "--episodes=7", "--json"});
  EXPECT_EQ(args.text("--config"), "a.json");
  EXPECT_EQ(args.integer_or("--episodes", 5, 1, 100), 7);
  EXPECT_TRUE(args.has("--json"));
  EXPECT_NO_THROW(args.finish());
}

TEST(Args, AbsentFlagsGiveTheirFallbacks) {
  Args args = parse({});
  EXPECT_EQ(args.text_or("--config", "fallback.json"), "fallback.json");
  EXPECT_EQ(args.integer_or("--episodes", 5, 1, 100), 5);
  EXPECT_FALSE(args.has("--json"));
}

TEST(Args, AnOptionValueMayStartWithADashOrBeEmpty) {
  Args args = parse({"--config", "-", "--episodes="});
  EXPECT_EQ(args.text("--config"), "-");
  EXPECT_THROW(args.integer_or("--episodes", 5, 1, 100), UsageError);
}

TEST(Args, HelpAnywhereWinsOverEveryOtherError) {
  EXPECT_THROW(parse({"--help"}), HelpRequested);
  EXPECT_THROW(parse({"-h"}), HelpRequested);
  EXPECT_THROW(parse({"--config", "a.json", "--help"}), HelpRequested);
  EXPECT_THROW(parse({"--bogus", "-h"}), HelpRequested);
  EXPECT_THROW(parse({"--json=false", "--json", "--help"}), HelpRequested);
}

TEST(Args, UnknownOptionIsNamed) {
  EXPECT_EQ(usage_error_of({"--bogus"}), "unknown option --bogus");
  EXPECT_EQ(usage_error_of({"--bogus=1"}), "unknown option --bogus");
  EXPECT_EQ(usage_error_of({"--Config", "a.json"}), "unknown option --Config");
}

TEST(Args, SwitchGivenAValueIsAnError) {
  EXPECT_EQ(usage_error_of({"--json=false"}), "--json is a switch and takes no value (given \"false\")");
  EXPECT_EQ(usage_error_of({"--json="}), "--json is a switch and takes no value (given \"\")");
}

TEST(Args, SwitchDoesNotSwallowTheNextWord) {
  Argv a({"--json", "extra"});
  Args args(a.argc(), a.argv(), 1, {}, {"--json"});
  EXPECT_TRUE(args.has("--json"));
  ASSERT_EQ(args.positional().size(), 1u);
  EXPECT_EQ(args.positional()[0], "extra");
}

TEST(Args, FlagGivenTwiceIsAnError) {
  EXPECT_EQ(usage_error_of({"--config", "a", "--config", "b"}), "--config given twice");
  EXPECT_EQ(usage_error_of({"--config=a", "--config", "a"}), "--config given twice");
  EXPECT_EQ(usage_error_of({"--json", "--json"}), "--json given twice");
}

TEST(Args, RepeatableOptionsKeepEveryValueInOrder) {
  Argv a({"--allow-origin", "http://a:1", "--config", "c", "--allow-origin=http://b:2"});
  Args args(a.argc(), a.argv(), 1, {"--config"}, {}, {"--allow-origin"});
  EXPECT_EQ(args.texts("--allow-origin"), (std::vector<std::string>{"http://a:1", "http://b:2"}));
  EXPECT_EQ(args.text("--config"), "c");
  Argv none({});
  Args empty(none.argc(), none.argv(), 1, {}, {}, {"--allow-origin"});
  EXPECT_TRUE(empty.texts("--allow-origin").empty());
  // A repeatable option still needs its value; others given twice stay errors.
  Argv missing({"--allow-origin"});
  EXPECT_THROW(Args(missing.argc(), missing.argv(), 1, {}, {}, {"--allow-origin"}), UsageError);
  Argv twice({"--config", "a", "--config", "b"});
  EXPECT_THROW(Args(twice.argc(), twice.argv(), 1, {"--config"}, {}, {"--allow-origin"}), UsageError);
}

TEST(Args, OptionWithoutItsValueIsAnError) {
  EXPECT_EQ(usage_error_of({"--config"}), "--config: missing value");
  EXPECT_EQ(usage_error_of({"--json", "--episodes"}), "--episodes: missing value");
}

TEST(Args, RequiredOptionMissingIsNamed) {
  Args args = parse({});
  try {
    args.text("--config");
    FAIL() << "no UsageError";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--config is required");
  }
}

TEST(Args, IntegersOutsideTheirRangeNameTheFlagAndTheRange) {
  for (const char* bad : {"0", "101", "7x", "x", "99999999999999999999", "-3"}) {
    Args args = parse({"--episodes", bad});
    try {
      args.integer_or("--episodes", 5, 1, 100);
      FAIL() << bad << ": no UsageError";
    } catch (const UsageError& e) {
      EXPECT_EQ(std::string(e.what()), "--episodes = \"" + std::string(bad) + "\": expected an integer in [1, 100]");
    }
  }
  EXPECT_EQ(parse({"--episodes", "1"}).integer_or("--episodes", 5, 1, 100), 1);
  EXPECT_EQ(parse({"--episodes", "100"}).integer_or("--episodes", 5, 1, 100), 100);
}

TEST(Args, PositionalArgumentsAreKeptAndFinishRejectsThem) {
  Args args = parse({"sim", "--json", "more"});
  EXPECT_EQ(args.positional(), (std::vector<std::string>{"sim", "more"}));
  try {
    args.finish();
    FAIL() << "no UsageError";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "unexpected argument \"sim\"");
  }
}

TEST(Args, ParsingStartsAtFirst) {
  Argv a({"bench", "--json"});
  Args args(a.argc(), a.argv(), 2, {}, {"--json"});
  EXPECT_TRUE(args.has("--json"));
  EXPECT_TRUE(args.positional().empty());
}

TEST(Args, AskingForAnUndeclaredFlagIsAProgrammingError) {
  Args args = parse({});
  EXPECT_THROW(args.text_or("--seed", ""), std::logic_error);
  EXPECT_THROW(args.has("--config"), std::logic_error);                // an option, not a switch
  EXPECT_THROW(args.integer_or("--json", 0, 0, 1), std::logic_error);  // a switch, not an option
}

// What run_with_exit_codes returned and printed.
struct Outcome {
  int code = -1;
  std::string out, err;
};

// Runs `body` under run_with_exit_codes("prog", "prog [--x]", ...), capturing std::cout and std::cerr.
Outcome run_body(const std::function<int()>& body) {
  std::ostringstream out, err;
  auto* old_out = std::cout.rdbuf(out.rdbuf());
  auto* old_err = std::cerr.rdbuf(err.rdbuf());
  Outcome o;
  o.code = isac::cli::run_with_exit_codes("prog", "prog [--x]", body);
  std::cout.rdbuf(old_out);
  std::cerr.rdbuf(old_err);
  o.out = out.str();
  o.err = err.str();
  return o;
}

TEST(RunWithExitCodes, MapsEachOutcomeToItsExitCode) {
  Outcome o = run_body([] { return 3; });
  EXPECT_EQ(o.code, 3);
  EXPECT_EQ(o.out + o.err, "");

  o = run_body([]() -> int { throw HelpRequested(); });
  EXPECT_EQ(o.code, 0);
  EXPECT_EQ(o.out, "usage: prog [--x]\n");
  EXPECT_EQ(o.err, "");

  o = run_body([]() -> int { throw UsageError("unknown option --y"); });
  EXPECT_EQ(o.code, 2);
  EXPECT_EQ(o.out, "");
  EXPECT_EQ(o.err, "prog: unknown option --y\nusage: prog [--x]\n");

  o = run_body([]() -> int { throw isac::sim::ConfigError("cfg.json: uav.q_max = -4 is out of range"); });
  EXPECT_EQ(o.code, 1);
  EXPECT_EQ(o.err, "prog: cfg.json: uav.q_max = -4 is out of range\n");

  o = run_body([]() -> int { throw std::runtime_error("disk full"); });
  EXPECT_EQ(o.code, 1);
  EXPECT_EQ(o.err, "prog: error: disk full\n");
}

TEST(Args, ParsedOrPassesTheValueThroughTheParserAndNamesABadOne) {
  const auto even = [](const std::string& text) {
    const int n = std::stoi(text);
    if (n % 2 != 0) throw std::invalid_argument(text + " is odd");
    return n;
  };
  Args absent = parse({});
  EXPECT_EQ(isac::cli::parsed_or(absent, "--episodes", -1, even), -1);
  Args given = parse({"--episodes", "4"});
  EXPECT_EQ(isac::cli::parsed_or(given, "--episodes", -1, even), 4);
  Args odd = parse({"--episodes=3"});
  try {
    isac::cli::parsed_or(odd, "--episodes", -1, even);
    ADD_FAILURE() << "no UsageError";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--episodes = 3: 3 is odd");
  }
}

}  // namespace
