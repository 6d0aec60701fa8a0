// Config: the validated, immutable parameters of a scenario (the paper's Table I plus the
// choices it leaves open). Loaded from config/*.json; every field is range-checked (the
// ranges are the ConfigParams table, config_params.hpp) and unknown keys are rejected, so a
// Config that exists is a valid one.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/sim/json_reader.hpp"

namespace isac::sim {

// A point in metres.
struct Vec3 {
  double x_m = 0, y_m = 0, z_m = 0;
};

// One drone-target family: RCS lognormal, i.e. Gaussian in dBsm.
struct TargetModel {
  // Short identifier, e.g. "3gpp_small_uav".
  std::string name;
  // Share of the scenario's targets drawn from this model (shares are normalised).
  double share = 1;
  // Mean RCS in dBsm.
  double rcs_mean_dbsm = 0;
  // Standard deviation of the RCS in dB.
  double rcs_std_db = 0;
  // Where the numbers come from.
  std::string source;
};

// How the per-step reward is formed from the sensed links.
enum class RewardMode {
  // Eq. 1 literally: sum of sensing SNR in dB over sensed links.
  kDbSum,
  // Sum over sensed links of (SNR - threshold) in dB: every detection counts positively.
  kDbAboveThreshold,
  // Sum of linear SNR over sensed links.
  kLinearSnr,
  // Number of sensed links.
  kSensedCount,
  // Number of targets sensed for the first time in the episode (the coverage gain).
  kNewTargets,
  // Number of distinct targets sensed this step (instantaneous coverage times q).
  kSensedTargets,
};

// How UAVs are placed at episode start.
enum class StartMode { kRandom, kCenter };

// How targets move: not at all, random waypoint, along corridor lanes, or round patrol loops.
enum class TargetMotion { kStatic, kRandomWaypoint, kCorridors, kPatrol };

// How targets are placed at episode start: uniformly, or in Gaussian clusters.
enum class TargetPlacement { kUniform, kClusters };

// Most clusters (targets.cluster_count), corridor lanes and patrol loops a config may give.
inline constexpr int kMaxTargetClusters = 64;
inline constexpr int kMaxCorridorLanes = 64;
inline constexpr int kMaxPatrolLoops = 64;

struct AreaConfig {
  double width_m = 1000, height_m = 1000;
};

struct EpisodeConfig {
  int max_steps = 100;
  double step_s = 1.0;
};

// Largest uav.count a config may give (the validator's upper bound); UAV ids are below it.
inline constexpr int kMaxUavCount = 1000;

struct UavConfig {
  int count = 5;
  double altitude_m = 25;
  double speed_mps = 20;
  double gain_dbi = 11;
  // Resolution limit: most links a UAV can sense per step.
  int q_max = 10;
  // The power levels a UAV may choose from, in dBm.
  std::vector<double> power_levels_dbm{0, 10, 20, 30};
  StartMode start = StartMode::kRandom;
};

struct SensingConfig {
  double carrier_hz = 28e9;
  double bs_tx_power_dbm = 46;
  double bs_gain_dbi = 11;
  double noise_dbm = -99;
  double threshold_db = -10;
  // Distances below this are floored to it (avoids infinite SNR at coincident points).
  double min_distance_m = 1;
};

struct TargetsConfig {
  int count = 100;
  double altitude_min_m = 10, altitude_max_m = 60;
  TargetMotion motion = TargetMotion::kStatic;
  // Random waypoint: the speed of each leg, uniform in [speed_min_mps, speed_max_mps]
  // (targets.speed_mps: [min, max], or one number for a fixed speed).
  double speed_min_mps = 5, speed_max_mps = 5;
  // Random waypoint: the pause at each waypoint, uniform in [pause_min_s, pause_max_s].
  double pause_min_s = 0, pause_max_s = 0;
  // Where targets are placed and move, [x_min, y_min, x_max, y_max] (m), inside the scenario's
  // area; empty means the whole area.
  std::vector<double> area_m;
  // How targets are placed at episode start (targets.placement).
  TargetPlacement placement = TargetPlacement::kUniform;
  // Clusters: their number, the standard deviation of each axis around a centre (m), and
  // fixed centres [x1, y1, x2, y2, ...] (m); empty means centres drawn per episode.
  int cluster_count = 3;
  double cluster_spread_m = 50;
  std::vector<double> cluster_centers_m;
  // Corridors: the lanes [x_entry, y_entry, x_exit, y_exit, ...] (m) and their full width (m).
  std::vector<double> corridor_lanes_m;
  double corridor_width_m = 20;
  // Patrol: the circular loops [x_centre, y_centre, radius, ...] (m).
  std::vector<double> patrol_loops_m;
  std::vector<TargetModel> models;
};

// A rectangle of the plane (m): where targets are placed and move.
struct TargetArea {
  double x_min_m = 0, y_min_m = 0, x_max_m = 0, y_max_m = 0;
};

struct CommConfig {
  double carrier_hz = 60e9;
  double bandwidth_hz = 2.16e9;
  double noise_dbm = -99;
  double path_loss_intercept_db = 68.08;
  double path_loss_slope_db = 22.5;
  double shadowing_std_db = 3.56;
  // Gain of each UAV's antenna on the inter-UAV link (dBi), counted at both ends:
  // P_r = P_t + 2 G - PL. 0 is the paper's P_r = P_t - PL.
  double antenna_gain_dbi = 0;
  // Gamma_1 < Gamma_2: lost at or below the first, decoded at or above the second.
  double sinr_lost_db = -10, sinr_decoded_db = 0;
  // Attenuation by spectral distance 0, 1, 2, ... (dB).
  std::vector<double> attenuation_db{0, 20, 40, 50, 60};
  // Attenuation beyond the table when |f_a - f_b| / f_a <= near_fraction, and otherwise.
  double attenuation_near_db = 95, attenuation_far_db = 110, near_fraction = 0.05;
  // Message dimension s.
  int message_size = 24;
  // Each UAV's input keeps only this many received messages, the strongest by SINR (decoded
  // or detected before lost); 0 keeps all M - 1 (the paper). Fixes the message slots at
  // min(n, M - 1).
  int max_received_messages = 0;
};

struct ObservationConfig {
  // Sensed SNR is reported as (snr_db - threshold_db) / snr_scale_db.
  double snr_scale_db = 20;
};

struct RewardConfig {
  RewardMode mode = RewardMode::kDbAboveThreshold;
  // Discount factor of the objective J (Eq. 3).
  double discount = 0.9;
};

struct BaselinesConfig {
  // Distance between the sweep lanes of the lawnmower (m).
  double lawnmower_lane_spacing_m = 100;
  // The greedy swarm counts a target as visited within this horizontal distance (m).
  double greedy_visit_radius_m = 30;
};

// The whole scenario. Sections owned by other modules ("train", "policy") are kept raw and
// validated by their owners.
struct Config {
  AreaConfig area;
  EpisodeConfig episode;
  UavConfig uav;
  SensingConfig sensing;
  std::vector<Vec3> base_stations;
  TargetsConfig targets;
  CommConfig comm;
  ObservationConfig observation;
  RewardConfig reward;
  BaselinesConfig baselines;
  // Raw sections for the learning modules; empty objects when absent.
  nlohmann::json train = nlohmann::json::object();
  nlohmann::json policy = nlohmann::json::object();
  // The document this config was read from (for checkpoints and logs).
  nlohmann::json source;
};

// Parses and validates a config document; throws ConfigError naming the key.
Config parse_config(const nlohmann::json& document);
// Reads and validates a config file; throws ConfigError (also for unreadable or malformed files).
Config load_config(const std::string& path);
// The rectangle targets are placed in and move in: targets.area_m, else the whole area.
TargetArea target_area(const Config& config);
// Name of a reward mode as written in config files.
std::string reward_mode_name(RewardMode mode);

}  // namespace isac::sim
