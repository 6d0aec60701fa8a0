#include "services/sim/config.hpp"

#include <gtest/gtest.h>

#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

using nlohmann::json;

json paper_json() { return testing::paper_config().source; }

std::string error_of(const json& doc) {
  try {
    parse_config(doc);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, PaperConfigHasTableOneValues) {
  const Config c = testing::paper_config();
  EXPECT_EQ(c.area.width_m, 1000);
  EXPECT_EQ(c.area.height_m, 1000);
  EXPECT_EQ(c.episode.max_steps, 100);
  EXPECT_EQ(c.uav.altitude_m, 25);
  EXPECT_EQ(c.uav.speed_mps, 20);
  EXPECT_EQ(c.sensing.carrier_hz, 28e9);
  EXPECT_EQ(c.comm.shadowing_std_db, 3.56);
  EXPECT_EQ(c.comm.antenna_gain_dbi, 11);  // Table I's UAV antenna gain, on the UAV link too
  EXPECT_EQ(c.sensing.bs_tx_power_dbm, 46);
  EXPECT_EQ(c.sensing.noise_dbm, -99);
  EXPECT_EQ(c.sensing.bs_gain_dbi, 11);
  EXPECT_EQ(c.uav.gain_dbi, 11);
  EXPECT_EQ(c.comm.sinr_lost_db, -10);
  EXPECT_EQ(c.comm.sinr_decoded_db, 0);
  EXPECT_EQ(c.sensing.threshold_db, -10);
  EXPECT_EQ(c.reward.discount, 0.9);
  EXPECT_EQ(c.train["learning_rate"].get<double>(), 1e-4);
  EXPECT_EQ(c.train["value_coef"].get<double>(), 0.014);
  EXPECT_EQ(c.train["batch_episodes"].get<int>(), 5);
  EXPECT_EQ(c.train["epochs"].get<int>(), 100);
  EXPECT_EQ(c.base_stations.size(), 4u);
}

TEST(Config, TargetModelsIncludeThe3gppAndSemkinFamilies) {
  const Config c = testing::paper_config();
  ASSERT_GE(c.targets.models.size(), 3u);
  EXPECT_EQ(c.targets.models[0].rcs_mean_dbsm, -12.81);
  EXPECT_EQ(c.targets.models[0].rcs_std_db, 3.74);
  double share = 0;
  for (const auto& m : c.targets.models) {
    share += m.share;
    EXPECT_FALSE(m.source.empty()) << m.name;
  }
  EXPECT_NEAR(share, 1.0, 1e-12);
  // Plastic and carbon-fibre airframes are about 7 dB apart, sigma about 6 dB.
  EXPECT_NEAR(c.targets.models[2].rcs_mean_dbsm - c.targets.models[1].rcs_mean_dbsm, 7.0, 1e-9);
  EXPECT_EQ(c.targets.models[1].rcs_std_db, 6.0);
}

TEST(Config, UnknownKeyIsRejected) {
  auto doc = paper_json();
  doc["uav"]["sped_mps"] = 3;
  EXPECT_NE(error_of(doc).find("uav.sped_mps: unknown key"), std::string::npos);
  auto doc2 = paper_json();
  doc2["extra"] = 1;
  EXPECT_NE(error_of(doc2).find("extra: unknown key"), std::string::npos);
}

TEST(Config, WrongTypeIsRejected) {
  auto doc = paper_json();
  doc["uav"]["count"] = "five";
  EXPECT_NE(error_of(doc).find("uav.count: expected an integer"), std::string::npos);
}

TEST(Config, OutOfRangeNamesTheRange) {
  auto doc = paper_json();
  doc["sensing"]["carrier_hz"] = -1;
  const auto e = error_of(doc);
  EXPECT_NE(e.find("sensing.carrier_hz = -1 is out of range"), std::string::npos) << e;
  doc = paper_json();
  doc["comm"]["antenna_gain_dbi"] = 100;
  const auto gain = error_of(doc);
  EXPECT_NE(gain.find("comm.antenna_gain_dbi = 100 is out of range [-30, 60]"), std::string::npos) << gain;
}

TEST(Config, ThresholdOrderIsChecked) {
  auto doc = paper_json();
  doc["comm"]["sinr_thresholds_db"] = {0, -10};
  EXPECT_NE(error_of(doc).find("g1 < g2"), std::string::npos);
}

TEST(Config, MissingSectionIsNamed) {
  auto doc = paper_json();
  doc.erase("comm");
  EXPECT_NE(error_of(doc).find("comm: missing required key"), std::string::npos);
}

TEST(Config, MalformedFileIsReported) {
  const std::string path = ::testing::TempDir() + "/bad.json";
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("{\"area\": ", f);
  std::fclose(f);
  try {
    load_config(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos);
  }
  EXPECT_THROW(load_config("/nonexistent/paper.json"), ConfigError);
}

}  // namespace
}  // namespace isac::sim
