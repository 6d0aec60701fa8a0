// Runs every executable and subcommand (isac and its subcommands, isac-twin, isac-agent)
// and checks the command-line rules every one of them shares (services/cli/args.hpp):
// --help and -h exit 0 with the usage on stdout, an unknown option exits 2 naming it, a
// switch given a value and a flag given twice exit 2.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

namespace {

// What one run printed, and how it exited.
struct ProgramRun {
  int exit_code = -1;
  std::string out, err;
};

// Runs `command` through /bin/sh with stdin closed; stdout and stderr captured apart.
ProgramRun run_shell(const std::string& command) {
  static int counter = 0;
  const std::string err_path =
      ::testing::TempDir() + "/command_line_err_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
  ProgramRun r;
  FILE* p = popen((command + " </dev/null 2>" + err_path).c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_path);
  std::stringstream err;
  err << in.rdbuf();
  r.err = err.str();
  std::remove(err_path.c_str());
  return r;
}

// A program with the words that select a subcommand ("isac eval", "isac bench sim", ...).
struct Program {
  std::string name;     // as the user types it, for messages
  std::string command;  // the built binary's path and the subcommand words
};

// Every program and subcommand this build has.
std::vector<Program> every_program() {
  const std::string isac = ISAC_BIN;
  std::vector<Program> p = {
      {"isac snapshot", isac + " snapshot"},
      {"isac eval", isac + " eval"},
      {"isac bench sim", isac + " bench sim"},
  };
#ifdef ISAC_TEST_WITH_TORCH
  p.push_back({"isac bench train", isac + " bench train"});
  p.push_back({"isac train", isac + " train"});
  p.push_back({"isac figures", isac + " figures"});
#endif
#ifdef ISAC_TEST_WITH_DDS
  p.push_back({"isac monitor", isac + " monitor"});
  p.push_back({"isac-twin", ISAC_TWIN_BIN});
  p.push_back({"isac-agent", ISAC_AGENT_BIN});
#endif
  return p;
}

TEST(CommandLine, EveryProgramIsCovered) {
  size_t expected = 3;
#ifdef ISAC_TEST_WITH_TORCH
  expected += 3;
#endif
#ifdef ISAC_TEST_WITH_DDS
  expected += 3;
#endif
  EXPECT_EQ(every_program().size(), expected);
}

TEST(CommandLine, TopLevelHelpPrintsEverySubcommand) {
  for (const char* help : {"--help", "-h", "help"}) {
    const ProgramRun r = run_shell(std::string(ISAC_BIN) + " " + help);
    EXPECT_EQ(r.exit_code, 0) << help << "\n" << r.err;
    EXPECT_NE(r.out.find("usage"), std::string::npos) << help << "\n" << r.out;
    for (const char* sub : {"isac snapshot", "isac eval", "isac bench sim"}) {
      EXPECT_NE(r.out.find(sub), std::string::npos) << help << ": " << sub;
    }
    EXPECT_EQ(r.err, "") << help;
  }
  const ProgramRun bare = run_shell(ISAC_BIN);
  EXPECT_EQ(bare.exit_code, 2);
  EXPECT_NE(bare.err.find("usage"), std::string::npos) << bare.err;
  const ProgramRun unknown = run_shell(std::string(ISAC_BIN) + " frobnicate");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("unknown subcommand \"frobnicate\""), std::string::npos) << unknown.err;
}

TEST(CommandLine, HelpExitsZeroWithTheUsageOnStdout) {
  for (const auto& p : every_program()) {
    // Alone, and anywhere on the line before errors that would otherwise win.
    for (const char* args : {"--help", "--bogus --json=false -h"}) {
      const ProgramRun r = run_shell(p.command + " " + args);
      EXPECT_EQ(r.exit_code, 0) << p.name << " " << args << "\n" << r.err;
      EXPECT_EQ(r.out.rfind("usage: ", 0), 0u) << p.name << " " << args << "\n" << r.out;
      EXPECT_NE(r.out.find(p.name), std::string::npos) << p.name << " " << args << "\n" << r.out;
      EXPECT_EQ(r.err, "") << p.name << " " << args;
    }
  }
  const ProgramRun bench = run_shell(std::string(ISAC_BIN) + " bench --help");
  EXPECT_EQ(bench.exit_code, 0) << bench.err;
  EXPECT_NE(bench.out.find("usage"), std::string::npos) << bench.out;
}

TEST(CommandLine, UnknownOptionExitsTwoNamingIt) {
  for (const auto& p : every_program()) {
    const ProgramRun r = run_shell(p.command + " --bogus");
    EXPECT_EQ(r.exit_code, 2) << p.name << "\n" << r.err;
    // Prefixed by the program ("isac eval: ", "isac bench: ", "isac-twin: ").
    EXPECT_EQ(r.err.rfind(p.name.substr(0, p.name.find(' ', 5)), 0), 0u) << p.name << "\n" << r.err;
    EXPECT_NE(r.err.find(": unknown option --bogus\n"), std::string::npos) << p.name << "\n" << r.err;
    EXPECT_NE(r.err.find("usage: "), std::string::npos) << p.name << "\n" << r.err;
    EXPECT_EQ(r.out, "") << p.name;
  }
}

TEST(CommandLine, SwitchGivenAValueExitsTwo) {
  std::vector<std::pair<std::string, std::string>> cases = {
      {"isac eval", std::string(ISAC_BIN) + " eval --policy lawnmower --episodes 1 --json=false"},
      {"isac bench sim", std::string(ISAC_BIN) + " bench sim --steps 1 --json=1"},
  };
#ifdef ISAC_TEST_WITH_DDS
  cases.push_back({"isac-twin", std::string(ISAC_TWIN_BIN) + " --episodes 1 --realtime=1"});
  cases.push_back({"isac-agent", std::string(ISAC_AGENT_BIN) + " --policy greedy --uav 0 --once=yes"});
#endif
  for (const auto& [name, command] : cases) {
    const ProgramRun r = run_shell(command);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("is a switch and takes no value"), std::string::npos) << command << "\n" << r.err;
    EXPECT_EQ(r.out, "") << command;
  }
}

TEST(CommandLine, FlagGivenTwiceExitsTwo) {
  std::vector<std::string> commands = {
      std::string(ISAC_BIN) + " eval --policy lawnmower --episodes 1 --episodes 2",
      std::string(ISAC_BIN) + " eval --policy lawnmower --episodes 1 --json --json",
      std::string(ISAC_BIN) + " snapshot --input a.json --input=b.json",
  };
#ifdef ISAC_TEST_WITH_DDS
  commands.push_back(std::string(ISAC_TWIN_BIN) + " --episodes 1 --seed 1 --seed 2");
  commands.push_back(std::string(ISAC_AGENT_BIN) + " --policy greedy --uav 0 --uav 1");
#endif
  for (const auto& command : commands) {
    const ProgramRun r = run_shell(command);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("given twice"), std::string::npos) << command << "\n" << r.err;
    EXPECT_EQ(r.out, "") << command;
  }
}

#ifdef ISAC_TEST_WITH_DDS
TEST(CommandLine, TwinHttpOptionsWithoutHttpOrMalformedExitTwo) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {std::string(ISAC_TWIN_BIN) + " --paused", "--paused: needs --http"},
      {std::string(ISAC_TWIN_BIN) + " --api-token-file /tmp/none", "--api-token-file: needs --http"},
      {std::string(ISAC_TWIN_BIN) + " --data /tmp/none", "needs --http"},
      {std::string(ISAC_TWIN_BIN) + " --web /tmp/none", "--web = /tmp/none: needs --http"},
      {std::string(ISAC_TWIN_BIN) + " --http 127.0.0.1:99999", "--http = 127.0.0.1:99999: expected HOST:PORT"},
      {std::string(ISAC_TWIN_BIN) + " --http nowhere", "--http = nowhere: expected HOST:PORT"},
  };
  for (const auto& [command, message] : cases) {
    const ProgramRun r = run_shell(command);
    EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("usage: "), std::string::npos) << command << "\n" << r.err;
  }
}
#endif

}  // namespace
