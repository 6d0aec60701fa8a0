#include "agents/policy/policy_config.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "services/sim/json_reader.hpp"
#include "services/sim/radio.hpp"
#include "services/sim/world.hpp"

namespace isac::policy {

int default_num_heads(int message_size, int num_uavs) {
  for (int h = std::min(message_size, num_uavs + 1); h > 1; --h) {
    if (message_size % h == 0) return h;
  }
  return 1;
}

PolicyConfig parse_policy_config(const sim::Config& config) {
  PolicyConfig p;
  p.obs_size = sim::obs_entry_offset(config.uav.q_max);  // header, then q_max entries
  p.message_size = config.comm.message_size;
  p.num_powers = static_cast<int>(config.uav.power_levels_dbm.size());
  p.num_uavs = config.uav.count;
  sim::JsonReader r(config.policy, "policy");
  p.num_heads = r.integer_or("heads", default_num_heads(p.message_size, p.num_uavs), 1, p.message_size);
  if (p.message_size % p.num_heads != 0) {
    throw sim::ConfigError("policy.heads = " + std::to_string(p.num_heads) +
                           ": must divide comm.message_size = " + std::to_string(p.message_size));
  }
  p.decoder_hidden = r.integer_or("decoder_hidden", 64, 1, 4096);
  const auto flag = [&r](const char* key) {
    if (!r.has(key)) return false;
    const nlohmann::json& v = r.raw(key);
    if (!v.is_boolean()) throw sim::ConfigError(std::string("policy.") + key + ": expected true or false");
    return v.get<bool>();
  };
  p.previous_move = flag("previous_move");
  p.step_fraction_steps = flag("step_fraction") ? config.episode.max_steps : 0;
  p.uav_index = flag("uav_index");
  r.finish();
  return p;
}

nlohmann::json policy_config_json(const PolicyConfig& c) {
  nlohmann::json out = {
      {"obs_size", c.obs_size},          {"message_size", c.message_size}, {"num_powers", c.num_powers},
      {"num_uavs", c.num_uavs},          {"heads", c.num_heads},           {"decoder_hidden", c.decoder_hidden},
      {"previous_move", c.previous_move}};
  // The later inputs only when on, so that checkpoints without them keep their old meta.
  if (c.step_fraction_steps > 0) out["step_fraction_steps"] = c.step_fraction_steps;
  if (c.uav_index) out["uav_index"] = true;
  return out;
}

void write_input_row(const PolicyConfig& c, const float* obs, const InputContext& context, float* out) {
  std::copy(obs, obs + c.obs_size, out);
  float* next = out + c.obs_size;
  if (c.previous_move) {
    std::fill(next, next + PolicyConfig::kPreviousMoveSize, 0.0f);
    const int move = context.previous_move;
    if (move >= 0 && move < PolicyConfig::kPreviousMoveSize) next[move] = 1.0f;
    next += PolicyConfig::kPreviousMoveSize;
  }
  if (c.step_fraction_steps > 0) {
    *next++ = static_cast<float>(std::min(1.0, static_cast<double>(context.step) / c.step_fraction_steps));
  }
  if (c.uav_index) {
    std::fill(next, next + c.num_uavs, 0.0f);
    if (context.uav >= 0 && context.uav < c.num_uavs) next[context.uav] = 1.0f;
  }
}

CommMode parse_comm_mode(const std::string& name) {
  if (name == "channel") return CommMode::kChannel;
  if (name == "none") return CommMode::kNone;
  if (name == "perfect") return CommMode::kPerfect;
  throw std::invalid_argument("communication mode \"" + name + "\": expected channel, none or perfect");
}

PowerMode parse_power_mode(const std::string& name) {
  if (name == "learned") return PowerMode::kLearned;
  if (name == "max") return PowerMode::kMax;
  throw std::invalid_argument("power mode \"" + name + "\": expected learned or max");
}

std::string comm_mode_name(CommMode mode) {
  switch (mode) {
    case CommMode::kChannel:
      return "channel";
    case CommMode::kNone:
      return "none";
    case CommMode::kPerfect:
      return "perfect";
  }
  return "?";
}

std::string power_mode_name(PowerMode mode) { return mode == PowerMode::kMax ? "max" : "learned"; }

ActionMode parse_action_mode(const std::string& name) {
  if (name == "sampled") return ActionMode::kSampled;
  if (name == "argmax") return ActionMode::kArgmax;
  throw std::invalid_argument("action mode \"" + name + "\": expected sampled or argmax");
}

std::string action_mode_name(ActionMode mode) { return mode == ActionMode::kArgmax ? "argmax" : "sampled"; }

int choose_action(const double* probs, int n, sim::Rng& rng, ActionMode mode) {
  const int drawn = sample_categorical(probs, n, rng);
  if (mode == ActionMode::kSampled) return drawn;
  return static_cast<int>(std::max_element(probs, probs + n) - probs);
}

void apply_comm_mode(CommMode mode, int num_slots, int message_size, const float* previous_messages, float* adapted) {
  if (mode == CommMode::kChannel) return;
  if (mode == CommMode::kPerfect && previous_messages == nullptr) return;
  const int as = sim::adapted_size_of(message_size);
  const int status = sim::adapted_status_offset(message_size), sender = sim::adapted_sender_offset(message_size);
  for (int slot = 0; slot < num_slots; ++slot) {
    float* a = adapted + static_cast<size_t>(slot) * as;
    const int j = static_cast<int>(a[sender]);
    if (mode == CommMode::kNone) {
      std::fill(a, a + message_size, 0.0f);
      a[status] = static_cast<float>(sim::LinkStatus::kLost);
    } else {
      std::copy(previous_messages + static_cast<size_t>(j) * message_size,
                previous_messages + static_cast<size_t>(j + 1) * message_size, a);
      a[status] = static_cast<float>(sim::LinkStatus::kDecoded);
    }
    a[sender] = static_cast<float>(j);
  }
}

void softmax(const float* logits, int n, double* probs) {
  double mx = logits[0];
  for (int i = 1; i < n; ++i) mx = std::max(mx, static_cast<double>(logits[i]));
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += probs[i] = std::exp(static_cast<double>(logits[i]) - mx);
  for (int i = 0; i < n; ++i) probs[i] /= sum;
}

int sample_categorical(const double* probs, int n, sim::Rng& rng) {
  const double u = rng.uniform();
  double acc = 0;
  for (int i = 0; i < n - 1; ++i) {
    acc += probs[i];
    if (u < acc) return i;
  }
  return n - 1;
}

}  // namespace isac::policy
