// Every program validates the whole config on load (services/scenario/validated_config.hpp): a
// bad train or policy section, which only `isac train` used to reject, and a scenario whose
// world arrays would not fit in memory exit 1 with the file and the field named.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

namespace {

namespace fs = std::filesystem;

// How one run exited and what it wrote to stderr.
struct ProgramRun {
  int exit_code = -1;
  std::string err;
};

// Runs `command` through /bin/sh with stdin empty and stdout discarded, bounded by timeout(1).
ProgramRun run_shell(const std::string& command) {
  static int counter = 0;
  const std::string err_path =
      ::testing::TempDir() + "/config_validation_err_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
  ProgramRun r;
  const int status = std::system(("timeout 120 " + command + " </dev/null >/dev/null 2>" + err_path).c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_path);
  std::stringstream err;
  err << in.rdbuf();
  r.err = err.str();
  std::remove(err_path.c_str());
  return r;
}

// A program and the arguments it needs to reach its config load (--config FILE follows).
struct Program {
  std::string name;
  std::string command;
};

// A folder of this test's files.
std::string scratch_dir() {
  const std::string dir = ::testing::TempDir() + "/config_validation_" + std::to_string(getpid());
  fs::create_directories(dir);
  return dir;
}

// Every program that loads a scenario from --config (a domain outside the tests' reserved 1..200).
std::vector<Program> config_loading_programs() {
  const std::string isac = ISAC_BIN, out = scratch_dir();
  std::vector<Program> p = {
      {"isac snapshot", isac + " snapshot --input -"},
      {"isac eval", isac + " eval --policy greedy --episodes 1"},
      {"isac bench sim", isac + " bench sim --steps 1"},
  };
#ifdef ISAC_TEST_WITH_TORCH
  p.push_back({"isac bench train", isac + " bench train --updates 1"});
  p.push_back({"isac train", isac + " train --epochs 1 --out " + out + "/train_run"});
  p.push_back({"isac figures", isac + " figures --quick --epochs 1 --out " + out + "/figures"});
#endif
#ifdef ISAC_TEST_WITH_DDS
  p.push_back({"isac-twin", std::string(ISAC_TWIN_BIN) + " --domain 222 --episodes 1 --join-timeout-ms 100"});
  p.push_back({"isac-agent", std::string(ISAC_AGENT_BIN) + " --domain 222 --policy greedy --uav 0 --once"});
#endif
  return p;
}

// The shipped scenario with `edit` applied, written to `name` in the scratch folder.
template <typename Edit>
std::string write_scenario(const std::string& name, Edit edit) {
  nlohmann::json doc;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> doc;
  edit(doc);
  const std::string path = scratch_dir() + "/" + name;
  std::ofstream(path) << doc.dump();
  return path;
}

// Runs every program on `config` and expects exit 1 with the file and every one of `words` named.
void expect_every_program_refuses(const std::string& config, const std::vector<std::string>& words,
                                  const std::string& shell_prefix = "") {
  for (const Program& p : config_loading_programs()) {
    const ProgramRun r = run_shell(shell_prefix + p.command + " --config " + config);
    EXPECT_EQ(r.exit_code, 1) << p.name << ": " << r.err;
    EXPECT_NE(r.err.find(config + ": "), std::string::npos) << p.name << " names no file: " << r.err;
    for (const std::string& w : words) EXPECT_NE(r.err.find(w), std::string::npos) << p.name << ": " << r.err;
  }
}

TEST(ConfigValidation, EveryProgramRejectsANegativeLearningRate) {
  const std::string config =
      write_scenario("bad_learning_rate.json", [](nlohmann::json& d) { d["train"]["learning_rate"] = -1; });
  expect_every_program_refuses(config, {"train.learning_rate"});
}

TEST(ConfigValidation, EveryProgramRejectsAnEmptyDecoder) {
  const std::string config =
      write_scenario("bad_decoder.json", [](nlohmann::json& d) { d["policy"]["decoder_hidden"] = 0; });
  expect_every_program_refuses(config, {"policy.decoder_hidden"});
}

TEST(ConfigValidation, EveryProgramRefusesAScenarioTooLargeForMemoryUpFront) {
  // The scenario, at the validator's maxima: 10,000 base stations x 1,000 UAVs x 10^6
  // targets (149 GiB of world arrays for one environment). A data-segment limit of 64 GiB
  // stands in for a small machine wherever the machine has more.
  const std::string config = write_scenario("too_large.json", [](nlohmann::json& d) {
    d["uav"]["count"] = 1000;
    d["targets"]["count"] = 1000000;
    nlohmann::json stations = nlohmann::json::array();
    for (int k = 0; k < 10000; ++k) stations.push_back({{"x_m", k % 1000}, {"y_m", k / 10}, {"z_m", 25}});
    d["base_stations"] = stations;
  });
  expect_every_program_refuses(
      config, {"uav.count = 1000", "base_stations = 10000", "targets.count = 1000000", "GiB for 1 environment"},
      "ulimit -d 67108864; ");
}

TEST(ConfigValidation, ACorrectScenarioStillRuns) {
  // The guard against a validator that refuses everything: the shipped scenario passes.
  const ProgramRun r = run_shell(std::string(ISAC_BIN) + " eval --policy greedy --episodes 1 --config " +
                                 ISAC_CONFIG_DIR + "/paper.json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace
