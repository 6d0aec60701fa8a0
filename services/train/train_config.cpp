// The train section's option table and everything it drives: parsing and validation, the
// JSON of logs and checkpoints and the docs table.
#include "services/train/train_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace isac::train {

namespace {

// Config names of the optimisers, credit modes and the comm modes heard while training.
const std::vector<std::pair<Optimizer, std::string>> kOptimizerNames{{Optimizer::kRmsprop, "rmsprop"},
                                                                     {Optimizer::kAdam, "adam"}};
const std::vector<std::pair<Credit, std::string>> kCreditNames{{Credit::kTeam, "team"}, {Credit::kAgent, "agent"}};
const std::vector<std::pair<Algorithm, std::string>> kAlgorithmNames{
    {Algorithm::kA2c, "a2c"}, {Algorithm::kPpo, "ppo"}, {Algorithm::kMappo, "mappo"}};
const std::vector<std::pair<CriticInput, std::string>> kCriticNames{{CriticInput::kShared, "shared"},
                                                                    {CriticInput::kCentralised, "centralised"}};
const std::vector<std::pair<ValueLoss, std::string>> kValueLossNames{{ValueLoss::kMse, "mse"},
                                                                     {ValueLoss::kHuber, "huber"}};
// Keys that only MAPPO reads: a section with another algorithm that sets one is rejected.
const std::vector<std::string> kMappoOnlyKeys{
    "critic",     "critic_grid", "critic_hidden", "critic_learning_rate", "value_norm",        "value_norm_beta",
    "value_loss", "huber_delta", "value_clip",    "orthogonal_init",      "data_chunk_length", "minibatches"};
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
std::string critic_input_name(CriticInput critic) { return name_of(kCriticNames, critic); }
std::string value_loss_name(ValueLoss loss) { return name_of(kValueLossNames, loss); }

bool is_mappo_only_option(const std::string& key) {
  return std::find(kMappoOnlyKeys.begin(), kMappoOnlyKeys.end(), key) != kMappoOnlyKeys.end();
}

const std::vector<std::pair<std::string, nlohmann::json>>& mappo_defaults() {
  // marlbenchmark/on-policy's config.py and the paper's MPE settings: Adam (lr 5e-4, eps 1e-5),
  // 10 epochs of 1 minibatch, clip 0.2, entropy 0.01, value loss weight 1, Huber 10, value
  // normalisation, clipped values, gradient norm 10, GAE 0.95, orthogonal init, chunks of 10.
  static const std::vector<std::pair<std::string, nlohmann::json>> defaults{
      {"optimizer", "adam"},     {"learning_rate", 5e-4},   {"adam_eps", 1e-5},
      {"ppo_epochs", 10},        {"ppo_clip", 0.2},         {"minibatches", 1},
      {"entropy_coef", 0.01},    {"value_coef", 1.0},       {"value_loss", "huber"},
      {"huber_delta", 10.0},     {"value_norm", true},      {"value_clip", 0.2},
      {"grad_clip_norm", 10.0},  {"gae_lambda", 0.95},      {"normalize_advantage", true},
      {"orthogonal_init", true}, {"data_chunk_length", 10}, {"critic", "centralised"}};
  return defaults;
}

namespace {

// The options of the paper's A2C and its shaping, curriculum and threads, in docs order.
std::vector<TrainOption> a2c_options() {
  using C = TrainConfig;
  return {
      choice("optimizer", &C::optimizer, kOptimizerNames,
             "`\"rmsprop\"` (the paper's) or `\"adam\"` (MAPPO's; β = 0.9, 0.999, no weight decay)"),
      number("learning_rate", &C::learning_rate, 1e-8, 1, "", "Table I"),
      number("value_coef", &C::value_coef, 0, 1e6, "", "β, the weight of the value loss (Table I)"),
      number("entropy_coef", &C::entropy_coef, 0, 1e3, "", "entropy bonus weight (0: the paper's loss)"),
      number("grad_clip_norm", &C::grad_clip_norm, 0, 1e9, "", "gradient-norm clipping threshold, 0 = off"),
      number("rmsprop_alpha", &C::rmsprop_alpha, 0, 0.999999, "", "RMSProp smoothing constant"),
      number("rmsprop_eps", &C::rmsprop_eps, 1e-12, 1, "", "RMSProp epsilon"),
      number("adam_eps", &C::adam_eps, 1e-12, 1, "", "Adam epsilon"),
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
      number("gamma", &C::gamma, 0, 1, "",
             "discount of the returns the learner forms (0: the scenario's `reward.discount`, the paper's 0.9; the "
             "reported discounted reward always uses `reward.discount`)"),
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
  };
}

// The options of the other algorithms (PPO, MAPPO) and of imitation, in docs order.
std::vector<TrainOption> algorithm_options() {
  using C = TrainConfig;
  return {
      choice("algorithm", &C::algorithm, kAlgorithmNames,
             "`\"a2c\"`: one gradient step per batch (the paper); `\"ppo\"`: the clipped surrogate, "
             "`ppo_epochs` steps per batch with the advantages of the first; `\"mappo\"`: Yu et al. 2022 (see "
             "\"MAPPO\"; the keys it leaves out take MAPPO's defaults)"),
      integer("ppo_epochs", &C::ppo_epochs, 1, 100, "passes", "PPO, MAPPO: passes over each batch"),
      number("ppo_clip", &C::ppo_clip, 0.01, 1, "", "PPO: the probability ratio is clipped to [1 − ε, 1 + ε]"),
      choice("critic", &C::critic, kCriticNames,
             "MAPPO: `\"centralised\"`, a critic network on the global state (every UAV's position and power, "
             "a coverage grid, the step fraction); `\"shared\"`: the actor's own value head (independent PPO)"),
      integer("critic_grid", &C::critic_grid, 1, 64, "cells", "MAPPO: cells per side of the critic's coverage grid"),
      integer("critic_hidden", &C::critic_hidden, 4, 4096, "units", "MAPPO: width of the critic's two hidden layers"),
      number("critic_learning_rate", &C::critic_learning_rate, 0, 1, "",
             "MAPPO: learning rate of the centralised critic (0: `learning_rate`)"),
      flag("value_norm", &C::value_norm,
           "MAPPO: the critic predicts returns normalised by their running mean and std (debiased EMA)"),
      number("value_norm_beta", &C::value_norm_beta, 0, 0.9999999, "", "MAPPO: the EMA weight of value_norm"),
      choice("value_loss", &C::value_loss, kValueLossNames, "MAPPO: squared error or Huber loss of the value"),
      number("huber_delta", &C::huber_delta, 1e-6, 1e6, "", "MAPPO: where the Huber loss turns linear"),
      number("value_clip", &C::value_clip, 0, 1e6, "",
             "MAPPO: the value's change from the rollout's is clipped to ±value_clip in the loss (0: off)"),
      flag("orthogonal_init", &C::orthogonal_init,
           "MAPPO: orthogonal initial weights (gain √2 for hidden layers, 0.01 for the policy heads, 1 for the "
           "value), zero biases"),
      integer("data_chunk_length", &C::data_chunk_length, 0, 100000, "steps",
              "MAPPO: the update replays the LSTMs over chunks of this many steps, each from the states the "
              "rollout had at its start (truncated BPTT; 0: whole episodes from zero states)"),
      integer("minibatches", &C::minibatches, 1, 4096, "",
              "MAPPO: minibatches per pass, of the batch's chunks in a seeded random order"),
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
}

}  // namespace

const std::vector<TrainOption>& train_options() {
  static const std::vector<TrainOption> options = [] {
    std::vector<TrainOption> all = a2c_options();
    for (TrainOption& o : algorithm_options()) all.push_back(std::move(o));
    return all;
  }();
  return options;
}

namespace {

// The train section as read: with algorithm mappo, MAPPO's defaults for the keys it leaves
// out; with another algorithm, an error for a key that only MAPPO reads.
nlohmann::json effective_train_section(const nlohmann::json& section) {
  if (!section.is_object()) return section;
  const auto algorithm = section.find("algorithm");
  if (algorithm != section.end() && *algorithm == "mappo") {
    nlohmann::json with_defaults = section;
    for (const auto& [key, value] : mappo_defaults()) {
      if (!with_defaults.contains(key)) with_defaults[key] = value;
    }
    return with_defaults;
  }
  for (const std::string& key : kMappoOnlyKeys) {
    if (!section.contains(key)) continue;
    std::string message =
        "train." + key + " = " + section.at(key).dump() + ": applies to train.algorithm \"mappo\" only";
    message += " (this section's is " + (algorithm != section.end() ? algorithm->dump() : std::string("\"a2c\"")) + ")";
    throw sim::ConfigError(message);
  }
  return section;
}

}  // namespace

TrainConfig parse_train_section(const sim::Config& config) {
  TrainConfig t;
  const nlohmann::json section = effective_train_section(config.train);
  sim::JsonReader r(section, "train");
  for (const TrainOption& option : train_options()) option.read(r, t);
  r.finish();
  if (t.algorithm == Algorithm::kMappo && t.imitation != Imitation::kNone) {
    throw sim::ConfigError("train.imitation = \"" + imitation_name(t.imitation) +
                           "\": expected \"none\" with train.algorithm \"mappo\" (MAPPO learns without a teacher)");
  }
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
  for (const TrainOption& option : train_options()) {
    if (is_mappo_only_option(option.key) && t.algorithm != Algorithm::kMappo)
      continue;  // read back as a section, it must parse
    j[option.key] = option.json(t);
  }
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
