#include "services/sim/snapshot.hpp"

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

using nlohmann::json;

json example() {
  return json::parse(R"({
    "base_stations": [{"x": 0, "y": 0, "z": 25}, {"x": 900, "y": 0, "z": 25}],
    "targets": [{"x": 300, "y": 0, "z": 25, "rcs_dbsm": -12.8},
                {"x": 600, "y": 400, "z": 40, "rcs_dbsm": -5}],
    "uavs": [{"x": 400, "y": 0, "z": 25, "tx_power_dbm": 20},
             {"x": 500, "y": 0, "z": 25, "tx_power_dbm": 20},
             {"x": 650, "y": 380, "z": 25, "tx_power_dbm": 30}]
  })");
}

std::string error_of(const json& in) {
  try {
    evaluate_snapshot(in, testing::paper_config());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Snapshot, OneEntryPerTripleAndPair) {
  const json out = evaluate_snapshot(example(), testing::paper_config());
  EXPECT_EQ(out["sensing"].size(), 3u * 2 * 2);
  EXPECT_EQ(out["links"].size(), 3u * 2);
  // Triple (uav 0, bs 0, target 0) is the hand-computed -7.73 dB.
  const auto& first = out["sensing"][0];
  EXPECT_EQ(first["uav"], 0);
  EXPECT_EQ(first["bs"], 0);
  EXPECT_EQ(first["target"], 0);
  EXPECT_NEAR(first["snr_db"].get<double>(), -7.73, 0.01);
  EXPECT_TRUE(first["sensed"].get<bool>());
}

TEST(Snapshot, RewardIsEq1OverSensedLinks) {
  const json out = evaluate_snapshot(example(), testing::paper_config());
  double sum = 0;
  std::set<int> covered;
  for (const auto& s : out["sensing"]) {
    if (s["sensed"].get<bool>()) {
      sum += s["snr_db"].get<double>();
      covered.insert(s["target"].get<int>());
      EXPECT_GE(s["snr_db"].get<double>(), -10);
    }
  }
  EXPECT_NEAR(out["reward"].get<double>(), sum, 1e-9);
  EXPECT_DOUBLE_EQ(out["coverage"].get<double>(), covered.size() / 2.0);
}

TEST(Snapshot, QmaxOverrideLimitsLinksPerUav) {
  json in = example();
  in["params"] = {{"q_max", 1}};
  const json out = evaluate_snapshot(in, testing::paper_config());
  std::map<int, int> per_uav;
  for (const auto& s : out["sensing"])
    if (s["sensed"].get<bool>()) ++per_uav[s["uav"].get<int>()];
  for (const auto& [uav, n] : per_uav) EXPECT_LE(n, 1) << uav;
}

TEST(Snapshot, LinksUseZeroShadowingAndChannelIndex) {
  const json out = evaluate_snapshot(example(), testing::paper_config());
  // UAV 0 -> UAV 1: 100 m; interferer UAV 2 on channel 2 (40 dB below) at ~394 m from UAV 1.
  const auto& l = out["links"][0];
  EXPECT_EQ(l["tx"], 0);
  EXPECT_EQ(l["rx"], 1);
  const double gains_db = 2 * testing::paper_config().comm.antenna_gain_dbi;  // both ends
  const double pr = 20 + gains_db - (68.08 + 45);
  const double d21 = std::hypot(150.0, 380.0);
  const double pi = 30 + gains_db - (68.08 + 22.5 * std::log10(d21)) - 40;
  const double expected = pr - 10 * std::log10(std::pow(10, pi / 10) + std::pow(10, -9.9));
  EXPECT_NEAR(l["sinr_db"].get<double>(), expected, 1e-9);
  EXPECT_EQ(l["status"], "decoded");
}

TEST(Snapshot, RewardDoesNotChangeWhenUavsArePermuted) {
  json in = example();
  const json a = evaluate_snapshot(in, testing::paper_config());
  std::swap(in["uavs"][0], in["uavs"][2]);
  const json b = evaluate_snapshot(in, testing::paper_config());
  EXPECT_NEAR(a["reward"].get<double>(), b["reward"].get<double>(), 1e-9);
  EXPECT_EQ(a["coverage"], b["coverage"]);
}

TEST(Snapshot, ParamsOverrideTheBudget) {
  json in = example();
  in["params"] = {{"bs_tx_power_dbm", 56}};
  const json out = evaluate_snapshot(in, testing::paper_config());
  EXPECT_NEAR(out["sensing"][0]["snr_db"].get<double>(), -7.73 + 10, 0.01);
}

TEST(Snapshot, BadInputIsNamed) {
  json in = example();
  in["targets"] = json::array();
  EXPECT_NE(error_of(in).find("targets: expected 1 to"), std::string::npos);
  in = example();
  in["uavs"][1].erase("tx_power_dbm");
  EXPECT_NE(error_of(in).find("uavs[1].tx_power_dbm: missing required key"), std::string::npos);
  in = example();
  in["targets"][0]["x"] = 0;
  in["targets"][0]["y"] = 0;
  EXPECT_NE(error_of(in).find("base_stations[0] and targets[0] coincide"), std::string::npos);
  in = example();
  in["uavs"][1] = in["uavs"][0];
  EXPECT_NE(error_of(in).find("uavs[0] and uavs[1] coincide"), std::string::npos);
  in = example();
  in["params"] = {{"carrier", 1}};
  EXPECT_NE(error_of(in).find("params.carrier: unknown key"), std::string::npos);
  in = example();
  in["params"] = {{"q_max", 0}};
  EXPECT_NE(error_of(in).find("params.q_max = 0 is out of range"), std::string::npos);
  EXPECT_NE(error_of(json::array()).find("expected an object"), std::string::npos);
}

TEST(Snapshot, DottedConfigKeysAndAliasesSetTheSameParameter) {
  struct Case {
    std::string alias, dotted;
    json value;
    // Further params under which the value shows in the output.
    json context = json::object();
  };
  // Only the attenuation table's first entry: other channels fall to near/far by frequency.
  const json by_frequency = {{"comm.attenuation_db", {0}}};
  const std::vector<Case> cases{
      {"carrier_hz", "sensing.carrier_hz", 30e9},
      {"bs_tx_power_dbm", "sensing.bs_tx_power_dbm", 40},
      {"bs_gain_dbi", "sensing.bs_gain_dbi", 5},
      {"uav_gain_dbi", "uav.gain_dbi", 7},
      {"noise_dbm", "sensing.noise_dbm", -90},
      {"sensing_threshold_db", "sensing.threshold_db", -5},
      {"q_max", "uav.q_max", 1},
      {"comm_carrier_hz", "comm.carrier_hz", 10e9, by_frequency},
      {"comm_bandwidth_hz", "comm.bandwidth_hz", 1e11, by_frequency},
      {"comm_noise_dbm", "comm.noise_dbm", -80},
      {"comm_antenna_gain_dbi", "comm.antenna_gain_dbi", 3},
      {"sinr_thresholds_db", "comm.sinr_thresholds_db", {-20, 20}},
  };
  for (const auto& c : cases) {
    json plain = example(), alias = example(), dotted = example();
    plain["params"] = c.context;
    alias["params"] = c.context;
    alias["params"][c.alias] = c.value;
    dotted["params"] = c.context;
    dotted["params"][c.dotted] = c.value;
    const json a = evaluate_snapshot(alias, testing::paper_config());
    EXPECT_EQ(a, evaluate_snapshot(dotted, testing::paper_config())) << c.alias;
    EXPECT_NE(a, evaluate_snapshot(plain, testing::paper_config())) << c.alias << " changes nothing";
  }
}

TEST(Snapshot, InterUavAntennaGainCountsAtBothEnds) {
  // Every received power, wanted and interfering, rises by twice the gain change: with noise
  // far below, SINR hardly moves; with noise dominant, it rises by 2 x 10 dB.
  json in = example();
  const json base = evaluate_snapshot(in, testing::paper_config());
  in["params"] = {{"comm.antenna_gain_dbi", testing::paper_config().comm.antenna_gain_dbi + 10},
                  {"comm.attenuation_db", {0, 500}},
                  {"comm.attenuation_near_db", 500},
                  {"comm.attenuation_far_db", 500}};
  json isolated = example();
  isolated["params"] = {
      {"comm.attenuation_db", {0, 500}}, {"comm.attenuation_near_db", 500}, {"comm.attenuation_far_db", 500}};
  const double before = evaluate_snapshot(isolated, testing::paper_config())["links"][0]["sinr_db"].get<double>();
  const double after = evaluate_snapshot(in, testing::paper_config())["links"][0]["sinr_db"].get<double>();
  EXPECT_NEAR(after - before, 20, 1e-6);
  EXPECT_NE(base["links"][0]["sinr_db"], before);  // the attenuation table was applied
}

TEST(Snapshot, ParamsAreValidatedAsInTheConfig) {
  json in = example();
  in["params"] = {{"comm.antenna_gain_dbi", 100}};
  EXPECT_NE(error_of(in).find("params.comm.antenna_gain_dbi = 100 is out of range [-30, 60]"), std::string::npos)
      << error_of(in);
  in["params"] = {{"comm_antenna_gain_dbi", 100}};
  EXPECT_NE(error_of(in).find("params.comm_antenna_gain_dbi = 100 is out of range [-30, 60]"), std::string::npos);
  in["params"] = {{"comm.sinr_thresholds_db", {0, -10}}};
  EXPECT_NE(error_of(in).find("params.comm.sinr_thresholds_db: expected [g1, g2] with g1 < g2"), std::string::npos);
  in["params"] = {{"uav.q_max", 1001}};
  EXPECT_NE(error_of(in).find("params.uav.q_max = 1001 is out of range [1, 1000]"), std::string::npos);
}

TEST(Snapshot, UnknownParamNamesItAndListsTheAllowedKeys) {
  json in = example();
  in["params"] = {{"comm.antena_gain_dbi", 1}};
  const auto e = error_of(in);
  EXPECT_NE(e.find("params.comm.antena_gain_dbi: unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("comm.antenna_gain_dbi"), std::string::npos) << e;
  EXPECT_NE(e.find("uav_gain_dbi"), std::string::npos) << e;  // the aliases too
  EXPECT_NE(e.find("docs/cli.md"), std::string::npos) << e;
  in["params"] = {{"uav.count", 3}};
  EXPECT_NE(error_of(in).find("params.uav.count: a config parameter the snapshot does not use"), std::string::npos)
      << error_of(in);
}

TEST(Snapshot, AliasAndDottedKeyTogetherAreAnError) {
  json in = example();
  in["params"] = {{"q_max", 2}, {"uav.q_max", 2}};
  EXPECT_NE(error_of(in).find("set the same parameter uav.q_max"), std::string::npos) << error_of(in);
}

}  // namespace
}  // namespace isac::sim
