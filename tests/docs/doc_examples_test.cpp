// Runs every example of docs/cli.md (the ```console blocks, convention in doc_examples.hpp)
// from the repository root with the built `isac` first on PATH, and checks that each prints
// what the doc shows; and checks the matcher itself, so that a changed number in the doc fails.
#include "tests/docs/doc_examples.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

namespace {

namespace fs = std::filesystem;
using isac::doc_examples::Example;
using isac::doc_examples::line_matches;
using isac::doc_examples::output_matches;
using isac::doc_examples::parse_examples;

// The whole text of a file (empty when it cannot be read).
std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A folder holding a link `isac` to the built binary, to put first on PATH.
std::string bin_dir() {
  static const std::string dir = [] {
    const fs::path d = fs::path(::testing::TempDir()) / ("doc_examples_bin_" + std::to_string(getpid()));
    fs::create_directories(d);
    fs::remove(d / "isac");
    fs::create_symlink(ISAC_BIN, d / "isac");
    return d.string();
  }();
  return dir;
}

// What `command` prints (stdout and stderr together), run by /bin/sh in the repository root.
std::string run_example(const std::string& command) {
  const std::string script = "cd '" ISAC_SOURCE_DIR "' && unset ISAC_CONFIG_DIR && PATH='" + bin_dir() +
                             "':\"$PATH\" && { " + command + "\n} 2>&1 </dev/null";
  FILE* p = popen(script.c_str(), "r");
  std::string out;
  if (!p) return out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  pclose(p);
  return out;
}

// The examples of docs/cli.md.
std::vector<Example> cli_examples() { return parse_examples(read_file(ISAC_SOURCE_DIR "/docs/cli.md")); }

TEST(DocExamples, CliMdHasExamples) {
  const auto examples = cli_examples();
  EXPECT_GE(examples.size(), 5u);
  for (const auto& e : examples) EXPECT_NE(e.expected, "") << "docs/cli.md:" << e.line << ": no output shown";
}

TEST(DocExamples, EveryCliMdExamplePrintsWhatTheDocShows) {
  for (const auto& e : cli_examples()) {
    const std::string actual = run_example(e.command);
    EXPECT_TRUE(output_matches(e.expected, actual))
        << "docs/cli.md:" << e.line << ": $ " << e.command << "\n--- the doc shows:\n"
        << e.expected << "--- it printed:\n"
        << actual;
  }
}

// A changed number in an example's shown output must make it fail: change the last digit of
// every shown number in turn, in one example that prints numbers, and run it each time.
TEST(DocExamples, AChangedNumberInTheDocFails) {
  for (const auto& e : cli_examples()) {
    if (e.command.rfind("isac snapshot --input", 0) != 0) continue;
    const std::string actual = run_example(e.command);
    ASSERT_TRUE(output_matches(e.expected, actual)) << actual;
    int changed = 0;
    for (size_t k = 0; k < e.expected.size(); ++k) {
      const char c = e.expected[k];
      const bool last_digit =
          std::isdigit(static_cast<unsigned char>(c)) &&
          (k + 1 == e.expected.size() || !std::isdigit(static_cast<unsigned char>(e.expected[k + 1])));
      if (!last_digit) continue;
      std::string wrong = e.expected;
      wrong[k] = c == '9' ? '8' : static_cast<char>(c + 1);
      EXPECT_FALSE(output_matches(wrong, actual)) << "still matches with " << wrong.substr(k > 20 ? k - 20 : 0, 40);
      ++changed;
    }
    EXPECT_GE(changed, 10);
    return;
  }
  FAIL() << "docs/cli.md has no `isac snapshot --input` example";
}

TEST(DocExamples, ParsesOnlyConsoleBlocks) {
  const auto examples =
      parse_examples("text\n```sh\n$ not run\n```\n```console\n$ echo a \\\nb\na b\n$ true\n```\n$ outside\n");
  ASSERT_EQ(examples.size(), 2u);
  EXPECT_EQ(examples[0].command, "echo a b");
  EXPECT_EQ(examples[0].expected, "a b\n");
  EXPECT_EQ(examples[0].line, 6);
  EXPECT_EQ(examples[1].command, "true");
  EXPECT_EQ(examples[1].expected, "");
}

TEST(DocExamples, NumbersMatchOnlyAsRoundingsOfThePrintedOnes) {
  EXPECT_TRUE(line_matches("\"sinr_db\": 27.92,", "\"sinr_db\": 27.92,"));
  EXPECT_FALSE(line_matches("\"sinr_db\": 5.92,", "\"sinr_db\": 27.92,"));
  EXPECT_FALSE(line_matches("\"sinr_db\": 27.93,", "\"sinr_db\": 27.92,"));
  EXPECT_TRUE(line_matches("-7.7255", "-7.725467583341967"));
  EXPECT_FALSE(line_matches("-7.7254", "-7.725467583341967"));
  EXPECT_FALSE(line_matches("7.7255", "-7.725467583341967"));
  EXPECT_FALSE(line_matches("-7.725467583341967", "-7.7255"));  // the doc may not add digits
  EXPECT_TRUE(line_matches("1", "1.4"));
  EXPECT_FALSE(line_matches("1", "1.6"));
  EXPECT_FALSE(line_matches("1.0", "1"));  // nor write a printed integer as a decimal
  EXPECT_FALSE(line_matches("coverage 99.0 %", "coverage 99.0 %  "));
  EXPECT_FALSE(line_matches("episode 1", "episode  1"));
}

TEST(DocExamples, DotsStandForAnyLines) {
  EXPECT_TRUE(output_matches("a\n...\nd\n", "a\nb\nc\nd\n"));
  EXPECT_TRUE(output_matches("a\n...\nd\n", "a\nd\n"));
  EXPECT_FALSE(output_matches("a\n...\nd\n", "a\nb\nc\n"));
  EXPECT_FALSE(output_matches("a\nb\n", "a\nb\nc\n"));
  EXPECT_FALSE(output_matches("a\nb\nc\n", "a\nb\n"));
}

}  // namespace
