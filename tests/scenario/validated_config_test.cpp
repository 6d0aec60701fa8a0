// The whole-config load of services/scenario (every program's): the shipped scenario passes
// unchanged; a bad policy or train section, which services/sim does not read, is refused with
// the origin and the dotted field named; a file's errors name the file.
#include "services/scenario/validated_config.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace isac::scenario {
namespace {

// The shipped paper scenario's document.
nlohmann::json paper_document() {
  nlohmann::json doc;
  std::ifstream(std::string(ISAC_CONFIG_DIR) + "/paper.json") >> doc;
  return doc;
}

// The message of the sim::ConfigError that validating `doc` as `origin` throws ("" if none).
std::string refusal(const nlohmann::json& doc, const std::string& origin) {
  try {
    validate_whole_config(sim::parse_config(doc), origin);
  } catch (const sim::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ScenarioValidation, TheShippedScenarioPassesUnchanged) {
  const std::string path = std::string(ISAC_CONFIG_DIR) + "/paper.json";
  const sim::Config config = load_validated_config(path);
  EXPECT_EQ(config.source, sim::load_config(path).source);
  EXPECT_EQ(refusal(paper_document(), "paper"), "");
}

TEST(ScenarioValidation, BadTrainAndPolicySectionsNameTheOriginAndTheField) {
  nlohmann::json train = paper_document();
  train["train"]["learning_rate"] = -1;
  ASSERT_NO_THROW(sim::parse_config(train));  // the world model does not read the train section
  const std::string t = refusal(train, "request body");
  EXPECT_EQ(t.rfind("request body: ", 0), 0u) << t;
  EXPECT_NE(t.find("train.learning_rate"), std::string::npos) << t;

  nlohmann::json policy = paper_document();
  policy["policy"]["decoder_hidden"] = 0;
  const std::string p = refusal(policy, "x.json");
  EXPECT_EQ(p.rfind("x.json: ", 0), 0u) << p;
  EXPECT_NE(p.find("policy.decoder_hidden"), std::string::npos) << p;
}

TEST(ScenarioValidation, AFileNamesItselfInItsRefusal) {
  nlohmann::json doc = paper_document();
  doc["train"]["learning_rate"] = -1;
  const std::string path = ::testing::TempDir() + "/scenario_bad_rate_" + std::to_string(getpid()) + ".json";
  std::ofstream(path) << doc.dump();
  try {
    load_validated_config(path);
    ADD_FAILURE() << "accepted " << path;
  } catch (const sim::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace isac::scenario
