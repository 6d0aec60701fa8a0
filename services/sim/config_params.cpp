#include "services/sim/config_params.hpp"

namespace isac::sim {

namespace {

// A number row.
ConfigParam number(std::string key, double min, double max, double& (*member)(Config&), bool required = true) {
  ConfigParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kNumber;
  p.required = required;
  p.min = min;
  p.max = max;
  p.number = member;
  return p;
}

// An integer row.
ConfigParam integer(std::string key, int min, int max, int& (*member)(Config&), bool required = true) {
  ConfigParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kInteger;
  p.required = required;
  p.min = min;
  p.max = max;
  p.integer = member;
  return p;
}

// A number-list row.
ConfigParam number_list(std::string key, double min, double max, size_t min_length, size_t max_length,
                        std::vector<double>& (*member)(Config&), bool required = true) {
  ConfigParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kNumberList;
  p.required = required;
  p.min = min;
  p.max = max;
  p.min_length = min_length;
  p.max_length = max_length;
  p.numbers = member;
  return p;
}

// An ordered-pair row setting two members.
ConfigParam ordered_pair(std::string key, double min, double max, bool strict, std::string form,
                         double& (*low)(Config&), double& (*high)(Config&), bool required = true) {
  ConfigParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kOrderedPair;
  p.required = required;
  p.min = min;
  p.max = max;
  p.strict_order = strict;
  p.order_form = std::move(form);
  p.number = low;
  p.pair_high = high;
  return p;
}

// An optional ordered pair [low, high] that may also be written as one number v ([v, v]).
ConfigParam pair_or_number(std::string key, double min, double max, double& (*low)(Config&), double& (*high)(Config&)) {
  ConfigParam p =
      ordered_pair(std::move(key), min, max, false, "[min, max] with min <= max, or one number", low, high, false);
  p.pair_from_number = true;
  return p;
}

// A choice row: the index of the name given selects the enum value.
ConfigParam choice(std::string key, std::vector<std::string> names, void (*choose)(Config&, int), bool required) {
  ConfigParam p;
  p.key = std::move(key);
  p.kind = ParamKind::kChoice;
  p.required = required;
  p.choices = std::move(names);
  p.choose = choose;
  return p;
}

// Marks a row a section may leave out.
constexpr bool kOptional = false;

// The rows, section by section in config-file order (the order errors are found in).

std::vector<ConfigParam> make_table() {
  return {
      number("area.width_m", 1, 1e6, [](Config& c) -> double& { return c.area.width_m; }),
      number("area.height_m", 1, 1e6, [](Config& c) -> double& { return c.area.height_m; }),
      integer("episode.max_steps", 1, 1000000, [](Config& c) -> int& { return c.episode.max_steps; }),
      number("episode.step_s", 1e-3, 3600, [](Config& c) -> double& { return c.episode.step_s; }),
      integer("uav.count", 1, kMaxUavCount, [](Config& c) -> int& { return c.uav.count; }),
      number("uav.altitude_m", 0, 10000, [](Config& c) -> double& { return c.uav.altitude_m; }),
      number("uav.speed_mps", 0, 1000, [](Config& c) -> double& { return c.uav.speed_mps; }),
      number("uav.gain_dbi", -50, 100, [](Config& c) -> double& { return c.uav.gain_dbi; }),
      integer("uav.q_max", 1, 1000, [](Config& c) -> int& { return c.uav.q_max; }),
      number_list("uav.power_levels_dbm", -100, 60, 1, 64,
                  [](Config& c) -> std::vector<double>& { return c.uav.power_levels_dbm; }),
      choice(
          "uav.start", {"random", "center"}, [](Config& c, int i) { c.uav.start = static_cast<StartMode>(i); },
          kOptional),
      number("sensing.carrier_hz", 1e6, 1e13, [](Config& c) -> double& { return c.sensing.carrier_hz; }),
      number("sensing.bs_tx_power_dbm", -100, 100, [](Config& c) -> double& { return c.sensing.bs_tx_power_dbm; }),
      number("sensing.bs_gain_dbi", -50, 100, [](Config& c) -> double& { return c.sensing.bs_gain_dbi; }),
      number("sensing.noise_dbm", -250, 50, [](Config& c) -> double& { return c.sensing.noise_dbm; }),
      number("sensing.threshold_db", -200, 200, [](Config& c) -> double& { return c.sensing.threshold_db; }),
      number(
          "sensing.min_distance_m", 1e-6, 1e3, [](Config& c) -> double& { return c.sensing.min_distance_m; },
          kOptional),
      integer("targets.count", 1, 1000000, [](Config& c) -> int& { return c.targets.count; }),
      ordered_pair(
          "targets.altitude_m", 0, 1e5, false, "[min, max] with min <= max",
          [](Config& c) -> double& { return c.targets.altitude_min_m; },
          [](Config& c) -> double& { return c.targets.altitude_max_m; }),
      choice(
          "targets.motion", {"static", "random_waypoint", "corridors", "patrol"},
          [](Config& c, int i) { c.targets.motion = static_cast<TargetMotion>(i); }, kOptional),
      pair_or_number(
          "targets.speed_mps", 1e-3, 1000, [](Config& c) -> double& { return c.targets.speed_min_mps; },
          [](Config& c) -> double& { return c.targets.speed_max_mps; }),
      ordered_pair(
          "targets.pause_s", 0, 1e6, false, "[min, max] with min <= max",
          [](Config& c) -> double& { return c.targets.pause_min_s; },
          [](Config& c) -> double& { return c.targets.pause_max_s; }, kOptional),
      number_list(
          "targets.area_m", 0, 1e6, 4, 4, [](Config& c) -> std::vector<double>& { return c.targets.area_m; },
          kOptional),
      choice(
          "targets.placement", {"uniform", "clusters"},
          [](Config& c, int i) { c.targets.placement = static_cast<TargetPlacement>(i); }, kOptional),
      integer(
          "targets.cluster_count", 1, kMaxTargetClusters, [](Config& c) -> int& { return c.targets.cluster_count; },
          kOptional),
      number(
          "targets.cluster_spread_m", 1e-3, 1e6, [](Config& c) -> double& { return c.targets.cluster_spread_m; },
          kOptional),
      number_list(
          "targets.cluster_centers_m", 0, 1e6, 2, 2 * kMaxTargetClusters,
          [](Config& c) -> std::vector<double>& { return c.targets.cluster_centers_m; }, kOptional),
      number_list(
          "targets.corridor_lanes_m", 0, 1e6, 4, 4 * kMaxCorridorLanes,
          [](Config& c) -> std::vector<double>& { return c.targets.corridor_lanes_m; }, kOptional),
      number(
          "targets.corridor_width_m", 0, 1e4, [](Config& c) -> double& { return c.targets.corridor_width_m; },
          kOptional),
      number_list(
          "targets.patrol_loops_m", 0, 1e6, 3, 3 * kMaxPatrolLoops,
          [](Config& c) -> std::vector<double>& { return c.targets.patrol_loops_m; }, kOptional),
      number("comm.carrier_hz", 1e6, 1e13, [](Config& c) -> double& { return c.comm.carrier_hz; }),
      number("comm.bandwidth_hz", 0, 1e12, [](Config& c) -> double& { return c.comm.bandwidth_hz; }),
      number("comm.noise_dbm", -250, 50, [](Config& c) -> double& { return c.comm.noise_dbm; }),
      number("comm.path_loss_intercept_db", -100, 300,
             [](Config& c) -> double& { return c.comm.path_loss_intercept_db; }),
      number("comm.path_loss_slope_db", 0, 200, [](Config& c) -> double& { return c.comm.path_loss_slope_db; }),
      number("comm.shadowing_std_db", 0, 50, [](Config& c) -> double& { return c.comm.shadowing_std_db; }),
      number(
          "comm.antenna_gain_dbi", -30, 60, [](Config& c) -> double& { return c.comm.antenna_gain_dbi; }, kOptional),
      ordered_pair(
          "comm.sinr_thresholds_db", -200, 200, true, "[g1, g2] with g1 < g2",
          [](Config& c) -> double& { return c.comm.sinr_lost_db; },
          [](Config& c) -> double& { return c.comm.sinr_decoded_db; }),
      number_list("comm.attenuation_db", 0, 500, 1, 1000,
                  [](Config& c) -> std::vector<double>& { return c.comm.attenuation_db; }),
      number("comm.attenuation_near_db", 0, 500, [](Config& c) -> double& { return c.comm.attenuation_near_db; }),
      number("comm.attenuation_far_db", 0, 500, [](Config& c) -> double& { return c.comm.attenuation_far_db; }),
      number("comm.near_fraction", 0, 1, [](Config& c) -> double& { return c.comm.near_fraction; }),
      integer("comm.message_size", 1, 4096, [](Config& c) -> int& { return c.comm.message_size; }),
      integer(
          "comm.max_received_messages", 0, kMaxUavCount - 1,
          [](Config& c) -> int& { return c.comm.max_received_messages; }, kOptional),
      number("observation.snr_scale_db", 1e-3, 1e4, [](Config& c) -> double& { return c.observation.snr_scale_db; }),
      choice(
          "reward.mode",
          {"db_sum", "db_above_threshold", "linear_snr", "sensed_count", "new_targets", "sensed_targets"},
          [](Config& c, int i) { c.reward.mode = static_cast<RewardMode>(i); }, true),
      number(
          "reward.discount", 0, 1, [](Config& c) -> double& { return c.reward.discount; }, kOptional),
      number(
          "baselines.lawnmower_lane_spacing_m", 1, 1e6,
          [](Config& c) -> double& { return c.baselines.lawnmower_lane_spacing_m; }, kOptional),
      number(
          "baselines.greedy_visit_radius_m", 0, 1e6,
          [](Config& c) -> double& { return c.baselines.greedy_visit_radius_m; }, kOptional),
  };
}

}  // namespace

std::string ConfigParam::section() const { return key.substr(0, key.find('.')); }

std::string ConfigParam::field() const { return key.substr(key.find('.') + 1); }

const std::vector<ConfigParam>& config_params() {
  static const std::vector<ConfigParam> table = make_table();
  return table;
}

const ConfigParam* find_config_param(const std::string& key) {
  for (const auto& p : config_params()) {
    if (p.key == key) return &p;
  }
  return nullptr;
}

void read_config_param(const ConfigParam& param, JsonReader& reader, const std::string& field, Config& config) {
  if (!param.required && !reader.has(field)) return;
  switch (param.kind) {
    case ParamKind::kNumber:
      param.number(config) = reader.number(field, param.min, param.max);
      return;
    case ParamKind::kInteger:
      param.integer(config) = reader.integer(field, static_cast<int>(param.min), static_cast<int>(param.max));
      return;
    case ParamKind::kNumberList:
      param.numbers(config) = reader.numbers(field, param.min, param.max, param.min_length, param.max_length);
      return;
    case ParamKind::kOrderedPair: {
      if (param.pair_from_number && reader.has(field) && reader.raw(field).is_number()) {
        param.number(config) = param.pair_high(config) = reader.number(field, param.min, param.max);
        return;
      }
      const auto pair = reader.numbers(field, param.min, param.max, 2, 2);
      if (param.strict_order ? !(pair[0] < pair[1]) : pair[0] > pair[1]) {
        throw ConfigError(reader.key_path(field) + ": expected " + param.order_form);
      }
      param.number(config) = pair[0];
      param.pair_high(config) = pair[1];
      return;
    }
    case ParamKind::kChoice: {
      const std::string name = reader.text(field, param.choices);
      for (size_t i = 0; i < param.choices.size(); ++i) {
        if (param.choices[i] == name) param.choose(config, static_cast<int>(i));
      }
      return;
    }
  }
}

}  // namespace isac::sim
