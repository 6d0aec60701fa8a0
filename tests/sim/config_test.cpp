#include "services/sim/config.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "services/sim/config_params.hpp"
#include "tests/sim/test_util.hpp"

namespace isac::sim {
namespace {

using nlohmann::json;

json paper_json() { return testing::paper_config().source; }

std::string error_of(const json& doc) { return testing::config_error_of(doc); }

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
  EXPECT_NE(error_of(doc).find("uav.sped_mps: unknown key (expected one of count, altitude_m, speed_mps, gain_dbi, "
                               "q_max, power_levels_dbm, start)"),
            std::string::npos)
      << error_of(doc);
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
  doc = paper_json();
  doc["comm"]["max_received_messages"] = -1;
  const auto kept = error_of(doc);
  EXPECT_NE(kept.find("comm.max_received_messages = -1 is out of range [0, 999]"), std::string::npos) << kept;
}

TEST(ConfigParams, MaxReceivedMessagesIsOptionalAndKeepsAllByDefault) {
  auto doc = paper_json();
  ASSERT_FALSE(doc["comm"].contains("max_received_messages"));
  EXPECT_EQ(parse_config(doc).comm.max_received_messages, 0);
  doc["comm"]["max_received_messages"] = 3;
  EXPECT_EQ(parse_config(doc).comm.max_received_messages, 3);
  doc["comm"]["max_received_messages"] = 2.5;
  EXPECT_THROW(parse_config(doc), ConfigError);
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

// Every value the table reads of `c` (numbers, integers, lists, pairs), by dotted key.
std::map<std::string, std::vector<double>> table_values(Config c) {
  std::map<std::string, std::vector<double>> out;
  for (const auto& p : config_params()) {
    switch (p.kind) {
      case ParamKind::kNumber:
        out[p.key] = {p.number(c)};
        break;
      case ParamKind::kInteger:
        out[p.key] = {static_cast<double>(p.integer(c))};
        break;
      case ParamKind::kNumberList:
        out[p.key] = p.numbers(c);
        break;
      case ParamKind::kOrderedPair:
        out[p.key] = {p.number(c), p.pair_high(c)};
        break;
      case ParamKind::kChoice:
        break;
    }
  }
  return out;
}

TEST(ConfigParams, EachKeySetsItsOwnMember) {
  const auto paper = table_values(testing::paper_config());
  for (const auto& p : config_params()) {
    if (p.kind == ParamKind::kChoice) continue;
    auto doc = paper_json();
    json value;
    std::vector<double> expected;
    const double mid = p.kind == ParamKind::kInteger ? std::floor((p.min + p.max) / 2) : (p.min + p.max) / 2;
    if (p.kind == ParamKind::kNumber || p.kind == ParamKind::kInteger) {
      expected = {paper.at(p.key)[0] == mid ? p.min : mid};
      value = expected[0];
    } else if (p.key == "targets.area_m" || p.key == "targets.corridor_lanes_m") {
      // Four values, a rectangle (or a lane's two ends) inside the paper's 1000 m x 1000 m area.
      expected = {100, 200, 300, 400};
      value = expected;
    } else if (p.key == "targets.cluster_centers_m") {
      // targets.cluster_count (3) centres inside the area.
      expected = {100, 200, 300, 400, 500, 600};
      value = expected;
    } else if (p.key == "targets.patrol_loops_m") {
      // One loop [x_centre, y_centre, radius] inside the area.
      expected = {500, 500, 100};
      value = expected;
    } else {
      expected = {p.min, p.max};
      value = expected;
    }
    doc[p.section()][p.field()] = value;
    auto want = paper;
    want[p.key] = expected;
    EXPECT_EQ(table_values(parse_config(doc)), want) << p.key;
  }
}

TEST(ConfigParams, ChoicesSelectTheirEnumValues) {
  for (const auto* mode : {"db_sum", "db_above_threshold", "linear_snr", "sensed_count", "new_targets"}) {
    auto doc = paper_json();
    doc["reward"]["mode"] = mode;
    EXPECT_EQ(reward_mode_name(parse_config(doc).reward.mode), mode);
  }
  auto doc = paper_json();
  doc["uav"]["start"] = "center";
  doc["targets"]["motion"] = "random_waypoint";
  const Config c = parse_config(doc);
  EXPECT_EQ(c.uav.start, StartMode::kCenter);
  EXPECT_EQ(c.targets.motion, TargetMotion::kRandomWaypoint);
}

TEST(ConfigParams, OptionalKeysAndSectionsKeepTheDefaults) {
  auto doc = paper_json();
  doc["uav"].erase("start");
  doc["sensing"].erase("min_distance_m");
  doc["targets"].erase("motion");
  doc["targets"].erase("speed_mps");
  doc["comm"].erase("antenna_gain_dbi");
  doc.erase("observation");
  doc.erase("reward");
  doc.erase("baselines");
  const Config c = parse_config(doc);
  const Config defaults;
  EXPECT_EQ(c.uav.start, defaults.uav.start);
  EXPECT_EQ(c.sensing.min_distance_m, defaults.sensing.min_distance_m);
  EXPECT_EQ(c.targets.motion, defaults.targets.motion);
  EXPECT_EQ(c.targets.speed_min_mps, defaults.targets.speed_min_mps);
  EXPECT_EQ(c.targets.speed_max_mps, defaults.targets.speed_max_mps);
  EXPECT_EQ(c.targets.pause_min_s, defaults.targets.pause_min_s);
  EXPECT_EQ(c.targets.pause_max_s, defaults.targets.pause_max_s);
  EXPECT_TRUE(c.targets.area_m.empty());
  EXPECT_EQ(c.comm.antenna_gain_dbi, 0);
  EXPECT_EQ(c.observation.snr_scale_db, defaults.observation.snr_scale_db);
  EXPECT_EQ(c.reward.mode, RewardMode::kDbAboveThreshold);
  EXPECT_EQ(c.reward.discount, 0.9);
  EXPECT_EQ(c.baselines.lawnmower_lane_spacing_m, 100);
  EXPECT_EQ(c.baselines.greedy_visit_radius_m, 30);
  // A required key of an optional section is required once the section is there.
  doc["reward"] = json::object();
  EXPECT_NE(error_of(doc).find("reward.mode: missing required key"), std::string::npos) << error_of(doc);
}

TEST(ConfigParams, LookupByDottedKey) {
  ASSERT_NE(find_config_param("comm.antenna_gain_dbi"), nullptr);
  EXPECT_EQ(find_config_param("comm.antenna_gain_dbi")->field(), "antenna_gain_dbi");
  EXPECT_EQ(find_config_param("comm.antenna_gain_dbi")->section(), "comm");
  EXPECT_EQ(find_config_param("comm.antenna_gain"), nullptr);
}

TEST(Config, DuplicateKeyInAFileIsRejected) {
  const std::string path = ::testing::TempDir() + "/dup_config.json";
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("{\"area\": {\"width_m\": 1000, \"width_m\": 10}}", f);
  std::fclose(f);
  try {
    load_config(path);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": duplicate key \"width_m\" in area"), std::string::npos) << e.what();
  }
}

TEST(ConfigParams, TargetMotionKeysReadRangesAndFixedSpeeds) {
  auto doc = paper_json();
  doc["targets"]["motion"] = "random_waypoint";
  doc["targets"]["speed_mps"] = {5, 15};
  doc["targets"]["pause_s"] = {0, 10};
  doc["targets"]["area_m"] = {100, 200, 900, 800};
  Config c = parse_config(doc);
  EXPECT_EQ(c.targets.speed_min_mps, 5);
  EXPECT_EQ(c.targets.speed_max_mps, 15);
  EXPECT_EQ(c.targets.pause_min_s, 0);
  EXPECT_EQ(c.targets.pause_max_s, 10);
  const TargetArea a = target_area(c);
  EXPECT_EQ(a.x_min_m, 100);
  EXPECT_EQ(a.y_min_m, 200);
  EXPECT_EQ(a.x_max_m, 900);
  EXPECT_EQ(a.y_max_m, 800);
  // One number is a fixed speed (the shipped configs' "speed_mps": 5).
  doc["targets"]["speed_mps"] = 7;
  c = parse_config(doc);
  EXPECT_EQ(c.targets.speed_min_mps, 7);
  EXPECT_EQ(c.targets.speed_max_mps, 7);
  // Without targets.area_m the targets fly in the whole area.
  doc["targets"].erase("area_m");
  const TargetArea whole = target_area(parse_config(doc));
  EXPECT_EQ(whole.x_min_m, 0);
  EXPECT_EQ(whole.y_min_m, 0);
  EXPECT_EQ(whole.x_max_m, 1000);
  EXPECT_EQ(whole.y_max_m, 1000);
}

TEST(ConfigParams, BadTargetMotionValuesNameTheKeyAndTheRange) {
  const auto error_with = [](const char* key, const json& value) {
    auto doc = paper_json();
    doc["targets"]["motion"] = "random_waypoint";
    doc["targets"][key] = value;
    return error_of(doc);
  };
  EXPECT_NE(error_with("speed_mps", json{15, 5}).find("targets.speed_mps: expected [min, max] with min <= max"),
            std::string::npos)
      << error_with("speed_mps", json{15, 5});
  EXPECT_NE(error_with("speed_mps", 0).find("targets.speed_mps = 0 is out of range [0.001, 1000]"), std::string::npos)
      << error_with("speed_mps", 0);
  EXPECT_NE(error_with("speed_mps", json{1, 2, 3}).find("targets.speed_mps"), std::string::npos);
  EXPECT_NE(error_with("pause_s", json{-1, 3}).find("targets.pause_s"), std::string::npos)
      << error_with("pause_s", json{-1, 3});
  EXPECT_NE(error_with("pause_s", json{4, 3}).find("targets.pause_s: expected [min, max] with min <= max"),
            std::string::npos)
      << error_with("pause_s", json{4, 3});
  const std::string outside = error_with("area_m", json{0, 0, 1200, 500});
  EXPECT_NE(outside.find("targets.area_m = [0, 0, 1200, 500]: expected [x_min, y_min, x_max, y_max] with 0 <= "
                         "x_min < x_max <= area.width_m (1000) and 0 <= y_min < y_max <= area.height_m (1000)"),
            std::string::npos)
      << outside;
  EXPECT_NE(error_with("area_m", json{500, 0, 400, 500}).find("targets.area_m = [500, 0, 400, 500]"),
            std::string::npos);
  EXPECT_NE(error_with("area_m", json{0, 0, 500}).find("targets.area_m"), std::string::npos);
}

TEST(Config, MovingScenarioIsThePaperWithRandomWaypointTargets) {
  const Config paper = testing::paper_config();
  const Config moving = load_config(std::string(ISAC_CONFIG_DIR) + "/moving.json");
  EXPECT_EQ(moving.targets.motion, TargetMotion::kRandomWaypoint);
  EXPECT_EQ(moving.targets.speed_min_mps, 5);
  EXPECT_EQ(moving.targets.speed_max_mps, 15);
  EXPECT_EQ(moving.targets.pause_min_s, 0);
  EXPECT_EQ(moving.targets.pause_max_s, 10);
  // Everything else is the paper's scenario.
  auto a = moving.source, b = paper.source;
  a.erase("targets");
  b.erase("targets");
  EXPECT_EQ(a, b);
  auto ta = moving.source["targets"], tb = paper.source["targets"];
  for (const char* key : {"motion", "speed_mps", "pause_s"}) {
    ta.erase(key);
    tb.erase(key);
  }
  EXPECT_EQ(ta, tb);
}

}  // namespace
}  // namespace isac::sim
