// Checkpoint files, and the Policy handle's two origins: fresh weights or a checkpoint.
#include "agents/policy/checkpoint.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "agents/policy/policy_impl.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::policy {

namespace {

constexpr const char* kCheckpointFormat = "isac-policy-checkpoint/1";

// A policy size `key` of the meta object's policy section `p`, from `min` to 1000000.
int policy_size(const nlohmann::json& p, const std::string& file, const char* key, int min) {
  return static_cast<int>(checkpoint_integer(p, file, "policy", key, static_cast<uint64_t>(min), 1000000));
}

}  // namespace

uint64_t checkpoint_integer(const nlohmann::json& object, const std::string& file, const std::string& section,
                            const char* key, uint64_t min, uint64_t max) {
  const std::string name = file + ": " + section + "." + key;
  if (!object.contains(key)) throw std::runtime_error(name + " missing");
  const nlohmann::json& v = object.at(key);
  // Negative integers are below every min; unsigned ones are read as such (seeds use all 64 bits).
  const bool fits = v.is_number_unsigned() || (v.is_number_integer() && v.get<int64_t>() >= 0);
  if (!fits || v.get<uint64_t>() < min || v.get<uint64_t>() > max) {
    const bool bounded = max < static_cast<uint64_t>(std::numeric_limits<int>::max());
    throw std::runtime_error(name + " = " + v.dump() + ": expected an integer from " + std::to_string(min) +
                             (bounded ? " to " + std::to_string(max) : ""));
  }
  return v.get<uint64_t>();
}

void save_checkpoint(const std::string& path, const nlohmann::json& meta, Network& network,
                     torch::optim::Optimizer* optimizer, const at::Generator* init_generator) {
  nlohmann::json m = meta;
  m["format"] = kCheckpointFormat;
  m["policy"] = policy_config_json(network->config());
  torch::serialize::OutputArchive archive;
  archive.write("meta", c10::IValue(m.dump()));
  torch::serialize::OutputArchive net_archive;
  network->save(net_archive);
  archive.write("network", net_archive);
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive opt_archive;
    optimizer->save(opt_archive);
    archive.write("optimizer", opt_archive);
  }
  if (init_generator != nullptr) archive.write("init_rng", init_generator->get_state(), /*is_buffer=*/true);
  // Serialized in memory, then written here: a write that fails (a full disk) inside Torch's
  // file writer threw again from its destructor and aborted the program; this way it is an
  // error naming the file, and no .tmp is left behind.
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_file_atomically(path, bytes.str(), "the checkpoint");
}

void write_file_atomically(const std::string& path, const std::string& data, const std::string& what) {
  const std::filesystem::path final_path(path);
  if (final_path.has_parent_path()) std::filesystem::create_directories(final_path.parent_path());
  const std::string tmp = path + ".tmp";
  const auto fail = [&](const std::string& why) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot write " + what + " (" + why + ")");
  };
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(std::strerror(errno));
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.flush();
    if (!out) fail(errno != 0 ? std::strerror(errno) : "write failed");
    out.close();
    if (out.fail()) fail(errno != 0 ? std::strerror(errno) : "close failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, final_path, ec);
  if (ec) fail(ec.message());
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  if (!std::filesystem::is_regular_file(path)) throw std::runtime_error("checkpoint \"" + path + "\": no such file");
  try {
    archive_.load_from(path);
    c10::IValue meta;
    archive_.read("meta", meta);
    meta_ = sim::parse_json_text(meta.toStringRef(), "meta");
  } catch (const std::exception& e) {
    throw std::runtime_error("checkpoint \"" + path + "\": not a readable checkpoint (" +
                             std::string(e.what()).substr(0, 200) + ")");
  }
  const nlohmann::json format = meta_.is_object() ? meta_.value("format", nlohmann::json()) : nlohmann::json();
  if (format != kCheckpointFormat) {
    throw std::runtime_error(path + ": format = " + format.dump() + ": expected \"" + kCheckpointFormat + "\"");
  }
  for (const char* key : {"policy", "config"}) {
    if (!meta_.contains(key) || !meta_.at(key).is_object()) {
      throw std::runtime_error(path + ": " + key + (meta_.contains(key) ? ": expected an object" : " missing"));
    }
  }
}

PolicyConfig CheckpointReader::policy_config() const {
  const nlohmann::json& p = meta_.at("policy");
  PolicyConfig c;
  c.obs_size = policy_size(p, path_, "obs_size", sim::kObsHeaderSize);
  c.message_size = policy_size(p, path_, "message_size", 1);
  c.num_powers = policy_size(p, path_, "num_powers", 1);
  c.num_uavs = policy_size(p, path_, "num_uavs", 1);
  c.num_heads = policy_size(p, path_, "heads", 1);
  c.decoder_hidden = policy_size(p, path_, "decoder_hidden", 1);
  if (c.message_size % c.num_heads != 0) {
    throw std::runtime_error(path_ + ": policy.heads = " + std::to_string(c.num_heads) +
                             ": expected a divisor of policy.message_size = " + std::to_string(c.message_size));
  }
  if (p.contains("previous_move")) {
    if (!p.at("previous_move").is_boolean()) {
      throw std::runtime_error(path_ + ": policy.previous_move = " + p.at("previous_move").dump() +
                               ": expected true or false");
    }
    c.previous_move = p.at("previous_move").get<bool>();
  }
  // Inputs added later: absent in older checkpoints, which have neither.
  if (p.contains("step_fraction_steps")) c.step_fraction_steps = policy_size(p, path_, "step_fraction_steps", 0);
  if (p.contains("uav_index")) {
    if (!p.at("uav_index").is_boolean()) {
      throw std::runtime_error(path_ + ": policy.uav_index = " + p.at("uav_index").dump() + ": expected true or false");
    }
    c.uav_index = p.at("uav_index").get<bool>();
  }
  return c;
}

Network CheckpointReader::load_network() const {
  Network net(policy_config());
  try {
    torch::serialize::InputArchive net_archive;
    archive_.read("network", net_archive);
    net->load(net_archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path_ + ": network: the weights do not fit the stored policy sizes (" +
                             std::string(e.what_without_backtrace()).substr(0, 200) + ")");
  }
  return net;
}

bool CheckpointReader::load_optimizer(torch::optim::Optimizer& optimizer) const {
  torch::serialize::InputArchive opt_archive;
  if (!archive_.try_read("optimizer", opt_archive)) return false;
  optimizer.load(opt_archive);
  return true;
}

bool CheckpointReader::load_init_generator(at::Generator& generator) const {
  torch::Tensor state;
  if (!archive_.try_read("init_rng", state, /*is_buffer=*/true)) return false;
  generator.set_state(state);
  return true;
}

// ---------------------------------------------------------------------------------------
// Policy: fresh or loaded weights

Policy make_fresh_policy(const sim::Config& config, at::Generator& generator) {
  const PolicyConfig pc = parse_policy_config(config);
  return Policy(std::make_shared<Policy::Impl>(Policy::Impl{make_network(pc, generator), pc, config.source, ""}));
}

Policy::Policy(const sim::Config& config, uint64_t init_seed) {
  at::Generator generator = make_init_generator(init_seed);
  impl_ = make_fresh_policy(config, generator).impl();
}

Policy Policy::load(const std::string& checkpoint_path) {
  CheckpointReader reader(checkpoint_path);
  return Policy(std::make_shared<Impl>(
      Impl{reader.load_network(), reader.policy_config(), reader.meta().at("config"), checkpoint_path}));
}

const PolicyConfig& Policy::config() const { return impl_->config; }
const nlohmann::json& Policy::trained_config() const { return impl_->trained_config; }

int64_t Policy::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : impl_->network->parameters()) n += p.numel();
  return n;
}

void Policy::check_compatible(const sim::Model& model) const {
  const PolicyConfig& c = impl_->config;
  std::string mismatches;
  const auto compare = [&](const char* field, int stored, int scenario) {
    if (stored == scenario) return;
    mismatches += (mismatches.empty() ? "" : "; ") + std::string("policy.") + field + " = " + std::to_string(stored) +
                  ": the scenario has " + std::to_string(scenario);
  };
  compare("obs_size", c.obs_size, model.obs_size);
  compare("message_size", c.message_size, model.message_size);
  compare("num_powers", c.num_powers, model.num_powers);
  if (c.uav_index) compare("num_uavs (with policy.uav_index)", c.num_uavs, model.num_uavs);
  if (!mismatches.empty()) {
    throw std::invalid_argument((impl_->source.empty() ? std::string("fresh policy") : impl_->source) + ": " +
                                mismatches);
  }
}

}  // namespace isac::policy
