// The train section's option table and everything it drives: parsing and validation, the
// JSON of logs and checkpoints and the docs table.
#include "services/train/train_config.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace isac::train {

namespace {

// Config names of the optimisers, credit modes and the comm modes heard while training.
const std::vector<std::pair<Optimizer, std::string>> kOptimizerNames{{Optimizer::kRmsprop, "rmsprop"}};
const std::vector<std::pair<Credit, std::string>> kCreditNames{{Credit::kTeam, "team"}, {Credit::kAgent, "agent"}};
const std::vector<std::pair<Algorithm, std::string>> kAlgorithmNames{{Algorithm::kA2c, "a2c"},
                                                                     {Algorithm::kPpo, "ppo"}};
const std::vector<std::pair<Imitation, std::string>> kImitationNames{
    {Imitation::kNone, "none"},
    {Imitation::kLawnmower, "lawnmower"},
    {Imitation::kGreedy, "greedy"},
    {Imitation::kReplanningLawnmower, "replanning_lawnmower"},
    {Imitation::kNearestCornerLawnmower, "nearest_corner_lawnmower"}};
std::vector<std::pair<policy::CommMode, std::string>> comm_names() {
  std::vector<std::pair<policy::CommMode, std::string>> names;
  for (const policy::CommMode m : {policy::CommMode::kChannel, policy::CommMode::kPerfect, policy::CommMode::kNone}) {
    names.emplace_back(m, policy::comm_mode_name(m));
  }
  return names;
}

// The shortest text that reads back as `x`, exponents without padding ("1e-4", "0.014", "1e9").
std::string format_number(double x) {
  const bool scientific = x != 0 && (std::fabs(x) < 1e-3 || std::fabs(x) >= 1e5);
  char buf[64];
  for (int precision = 0; precision < 17; ++precision) {
    std::snprintf(buf, sizeof buf, scientific ? "%.*e" : "%.*f", precision, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  std::string text = buf;
  const size_t e = text.find('e');
  if (e == std::string::npos) return text;
  std::string exponent = text.substr(e + 1);
  const bool negative = exponent[0] == '-';
  exponent = exponent.substr(exponent[0] == '-' || exponent[0] == '+' ? 1 : 0);
  exponent = exponent.substr(std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  return text.substr(0, e) + "e" + (negative ? "-" : "") + exponent;
}

// "train.key = <value as written>: expected <what>".
[[noreturn]] void reject(const sim::JsonReader& reader, const std::string& key, const nlohmann::json& value,
                         const std::string& expected) {
  throw sim::ConfigError(reader.key_path(key) + " = " + value.dump() + ": expected " + expected);
}

std::string range_text(double min, double max) {
  std::string text = "[";
  text += format_number(min);
  text += ", ";
  text += format_number(max);
  text += "]";
  return text;
}

// A real number in [min, max].
TrainOption number(const char* key, double TrainConfig::*member, double min, double max, const char* unit,
                   const char* help) {
  const std::string allowed = range_text(min, max);
  return {key,
          unit,
          allowed,
          help,
          [=](sim::JsonReader& r, TrainConfig& c) {
            if (!r.has(key)) return;
            const nlohmann::json& v = r.raw(key);
            const double x = v.is_number() ? v.get<double>() : NAN;
            if (!std::isfinite(x) || x < min || x > max) reject(r, key, v, "a number in " + allowed);
            c.*member = x;
          },
          [=](const TrainConfig& c) { return nlohmann::json(c.*member); }};
}

// An integer in [min, max] (an integral floating-point value counts).
TrainOption integer(const char* key, int TrainConfig::*member, int min, int max, const char* unit, const char* help) {
  const std::string allowed = range_text(min, max);
  return {key,
          unit,
          allowed,
          help,
          [=](sim::JsonReader& r, TrainConfig& c) {
            if (!r.has(key)) return;
            const nlohmann::json& v = r.raw(key);
            const double x = v.is_number() ? v.get<double>() : NAN;
            if (!std::isfinite(x) || std::floor(x) != x || x < min || x > max) {
              reject(r, key, v, "an integer in " + allowed);
            }
            c.*member = static_cast<int>(x);
          },
          [=](const TrainConfig& c) { return nlohmann::json(c.*member); }};
}

// true or false.
TrainOption flag(const char* key, bool TrainConfig::*member, const char* help) {
  return {key,
          "",
          "`true`, `false`",
          help,
          [=](sim::JsonReader& r, TrainConfig& c) {
            if (!r.has(key)) return;
            const nlohmann::json& v = r.raw(key);
            if (!v.is_boolean()) reject(r, key, v, "true or false");
            c.*member = v.get<bool>();
          },
          [=](const TrainConfig& c) { return nlohmann::json(c.*member); }};
}

// One of the names of an enum.
template <typename Enum>
TrainOption choice(const char* key, Enum TrainConfig::*member, std::vector<std::pair<Enum, std::string>> names,
                   const char* help) {
  std::string allowed, quoted;
  for (const auto& [value, name] : names) {
    if (!allowed.empty()) {
      allowed += ", ";
      quoted += ", ";
    }
    allowed += '`';
    allowed += name;
    allowed += '`';
    quoted += '"';
    quoted += name;
    quoted += '"';
  }
  return {key,
          "",
          allowed,
          help,
          [=](sim::JsonReader& r, TrainConfig& c) {
            if (!r.has(key)) return;
            const nlohmann::json& v = r.raw(key);
            for (const auto& [value, name] : names) {
              if (v.is_string() && v.get<std::string>() == name) {
                c.*member = value;
                return;
              }
            }
            reject(r, key, v, "one of " + quoted);
          },
          [=](const TrainConfig& c) {
            for (const auto& [value, name] : names) {
              if (c.*member == value) return nlohmann::json(name);
            }
            return nlohmann::json();
          }};
}

// The config name of `value` in `names`.
template <typename Enum>
std::string name_of(const std::vector<std::pair<Enum, std::string>>& names, Enum value) {
  for (const auto& [v, name] : names) {
    if (v == value) return name;
  }
  return "?";
}

// A default value as the docs table writes it.
std::string default_text(const nlohmann::json& v) {
  if (v.is_string()) {
    std::string text = "`\"";
    text += v.get<std::string>();
    text += "\"`";
    return text;
  }
  if (v.is_number_float()) return format_number(v.get<double>());
  return v.dump();
}

}  // namespace

std::string optimizer_name(Optimizer optimizer) { return name_of(kOptimizerNames, optimizer); }
std::string credit_name(Credit credit) { return name_of(kCreditNames, credit); }
std::string algorithm_name(Algorithm algorithm) { return name_of(kAlgorithmNames, algorithm); }
std::string imitation_name(Imitation imitation) { return name_of(kImitationNames, imitation); }

const std::vector<TrainOption>& train_options() {
  using C = TrainConfig;
  static const std::vector<TrainOption> options{
      choice("optimizer", &C::optimizer, kOptimizerNames, "only RMSProp (the paper's)"),
      number("learning_rate", &C::learning_rate, 1e-8, 1, "", "Table I"),
      number("value_coef", &C::value_coef, 0, 1e6, "", "β, the weight of the value loss (Table I)"),
      number("entropy_coef", &C::entropy_coef, 0, 1e3, "", "entropy bonus weight (0: the paper's loss)"),
      number("grad_clip_norm", &C::grad_clip_norm, 0, 1e9, "", "gradient-norm clipping threshold, 0 = off"),
      number("rmsprop_alpha", &C::rmsprop_alpha, 0, 0.999999, "", "RMSProp smoothing constant"),
      number("rmsprop_eps", &C::rmsprop_eps, 1e-12, 1, "", "RMSProp epsilon"),
      integer("batch_episodes", &C::batch_episodes, 1, 4096, "episodes",
              "episodes per update, played side by side (Table I batch size)"),
      integer("episodes_per_epoch", &C::episodes_per_epoch, 1, 100000000, "episodes",
              "see \"Epoch\"; a multiple of `batch_episodes`"),
      integer("epochs", &C::epochs, 0, 1000000, "epochs", "Table I"),
      number("reward_scale", &C::reward_scale, 1e-12, 1e12, "",
             "the per-step reward is multiplied by this before forming returns; see \"Reward scale\""),
      flag("normalize_advantage", &C::normalize_advantage,
           "standardise the advantages of the policy term over the batch (zero mean, unit std)"),
      choice("credit", &C::credit, kCreditNames,
             "`\"team\"`: every UAV gets the team reward (the paper); `\"agent\"`: each UAV gets its own share "
             "of it (above)"),
      number("gae_lambda", &C::gae_lambda, 0, 1, "",
             "1 = Monte-Carlo returns; < 1 = GAE(λ) advantages with the value target A + V"),
      number("novelty_bonus", &C::novelty_bonus, 0, 1e9, "reward",
             "exploration shaping: reward for entering a grid cell no UAV of the environment has visited this "
             "episode (0 = off)"),
      number("novelty_cell_m", &C::novelty_cell_m, 1, 1e6, "m", "cell size of that grid"),
      choice("comm", &C::comm, comm_names(),
             "the other UAVs' messages the acting policy receives while training: `\"channel\"` (the world "
             "model's decoded / detected / lost, the paper), `\"perfect\"` (all decoded), `\"none\"` (zeroed); "
             "`isac eval --comm` chooses separately"),
      integer("comm_perfect_epochs", &C::comm_perfect_epochs, 0, 1000000, "epochs",
              "curriculum: the first N epochs hear every message decoded, the rest `comm` (0 = off)"),
      number("comm_bonus", &C::comm_bonus, 0, 1e9, "reward",
             "communication shaping: a UAV earns comm_bonus × the share of its M − 1 messages decoded this step "
             "(0 = off)"),
      flag("comm_bonus_power_only", &C::comm_bonus_power_only,
           "the comm bonus trains only the power head: kept out of the move head's and the critic's reward; the "
           "power term is weighted by its batch-centred (standardised with `normalize_advantage`) return"),
      number("comm_bonus_power_weight", &C::comm_bonus_power_weight, 0, 1e3, "",
             "weight of the power term against the move term with `comm_bonus_power_only`"),
      integer("comm_bonus_start_epoch", &C::comm_bonus_start_epoch, 0, 1000000, "epochs",
              "the comm bonus applies from this epoch on (derived from the epoch counter: resume-safe)"),
      flag("comm_bonus_team", &C::comm_bonus_team,
           "every UAV earns the team's comm bonus (the sum over UAVs) even with agent credit, so a UAV also pays "
           "for the interference it causes"),
      integer("threads", &C::threads, 1, 256, "threads",
              "threads of the update's large matrix products (≥ 2^22 multiply-adds, split by rows; "
              "`policy/gemm.hpp`)"),
      integer("rollout_threads", &C::rollout_threads, 1, 256, "threads",
              "threads of the rollout: the batch's environments in that many contiguous parts, each acted and "
              "stepped by its own thread for the whole episode (capped at `batch_episodes`; the result does not "
              "depend on it)"),
      integer("torch_threads", &C::torch_threads, 1, 256, "threads",
              "Torch intra-op threads (its element-wise operators; 2 made the loop slower here: 20.5–22.1k vs "
              "23.7–25.0k env-steps/s)"),
      choice("algorithm", &C::algorithm, kAlgorithmNames,
             "`\"a2c\"`: one gradient step per batch (the paper); `\"ppo\"`: the clipped surrogate, "
             "`ppo_epochs` steps per batch with the advantages of the first"),
      integer("ppo_epochs", &C::ppo_epochs, 1, 100, "passes", "PPO: optimiser steps over each batch"),
      number("ppo_clip", &C::ppo_clip, 0.01, 1, "", "PPO: the probability ratio is clipped to [1 − ε, 1 + ε]"),
      choice("imitation", &C::imitation, kImitationNames,
             "a scripted teacher whose move on the policy's own state (DAgger) is added as a cross-entropy term; "
             "`\"none\"`: the paper's loss; `\"replanning_lawnmower\"`: the lawnmower's sweep, a waypoint also "
             "reached once passed; `\"nearest_corner_lawnmower\"`: that sweep started from the strip's corner "
             "nearest the UAV's start"),
      number("imitation_coef", &C::imitation_coef, 0, 1e6, "", "weight of that term (per agent, as the policy term)"),
      integer("imitation_epochs", &C::imitation_epochs, 0, 1000000, "epochs",
              "the teacher's term applies in the first N epochs (derived from the epoch counter: resume-safe)"),
      integer("imitation_teacher_epochs", &C::imitation_teacher_epochs, 0, 1000000, "epochs",
              "the first N epochs fly the teacher's moves (behaviour cloning on its trajectories, no "
              "policy-gradient term); the other imitation epochs fly the policy's (DAgger)"),
      number("imitation_rl_weight", &C::imitation_rl_weight, 0, 1, "",
             "weight of the policy-gradient term in the DAgger epochs (0: pure DAgger, the policy learns only from "
             "the teacher)"),
      number("imitation_noise", &C::imitation_noise, 0, 1, "",
             "while the teacher flies, the probability that a UAV flies a uniformly random move instead (the "
             "label stays the teacher's: the clone sees how to recover, as in DART)"),
      flag("imitation_power", &C::imitation_power,
           "the power head imitates the teacher's power level too (the scripted teachers use the highest): a "
           "second cross-entropy term, not in `imitation_loss`"),
      number("imitation_learning_rate", &C::imitation_learning_rate, 0, 1, "",
             "learning rate of the imitation epochs, `learning_rate` after them (0: `learning_rate` throughout)"),
      number("imitation_lane_spacing_m", &C::imitation_lane_spacing_m, 0, 1e6, "m",
             "lane spacing of the sweep of `replanning_lawnmower` and `nearest_corner_lawnmower` (0: "
             "`baselines.lawnmower_lane_spacing_m`, the baseline's; the baseline itself never changes)"),
  };
  return options;
}

TrainConfig parse_train_section(const sim::Config& config) {
  TrainConfig t;
  sim::JsonReader r(config.train, "train");
  for (const TrainOption& option : train_options()) option.read(r, t);
  r.finish();
  if (t.episodes_per_epoch % t.batch_episodes != 0) {
    std::string message = "train.episodes_per_epoch = ";  // appended piecewise: GCC 12 -Wrestrict
    message += std::to_string(t.episodes_per_epoch);
    message += ": expected a multiple of train.batch_episodes = ";
    message += std::to_string(t.batch_episodes);
    throw sim::ConfigError(message);
  }
  return t;
}

TrainConfig parse_train_config(const sim::Config& config) {
  const TrainConfig t = parse_train_section(config);
  if (config.uav.count < 2) {
    std::string message = "uav.count = ";
    message += std::to_string(config.uav.count);
    message += ": expected at least 2 for training";
    throw sim::ConfigError(message);
  }
  return t;
}

TrainConfig parse_train_config(const sim::Config& config, const std::string& file) {
  try {
    return parse_train_config(config);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(file + ": " + e.what());
  }
}

nlohmann::json train_config_json(const TrainConfig& t) {
  nlohmann::json j = nlohmann::json::object();
  for (const TrainOption& option : train_options()) j[option.key] = option.json(t);
  return j;
}

std::string train_options_markdown() {
  const TrainConfig defaults;
  std::string out = "| key | default | allowed | unit | meaning |\n|---|---|---|---|---|\n";
  for (const TrainOption& o : train_options()) {
    for (const std::string& cell :
         {"`" + o.key + "`", default_text(o.json(defaults)), o.allowed, o.unit.empty() ? "–" : o.unit, o.help}) {
      out += "| ";
      out += cell;
      out += ' ';
    }
    out += "|\n";
  }
  return out;
}

}  // namespace isac::train
