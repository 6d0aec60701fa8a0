#include "agents/uav/policy_offer_loader.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <span>
#include <stdexcept>

#include "services/digest/sha256.hpp"

namespace isac::uav {

namespace fs = std::filesystem;

std::unique_ptr<LoadedPolicyOffer> load_policy_offer(const isac::msg::PolicyOffer& offer, const sim::Model& model,
                                                     const std::string& actions) {
  const std::string what = "policy offer " + offer.name();
  const std::string digest = digest::sha256_hex(std::span<const uint8_t>(offer.bytes().data(), offer.bytes().size()));
  if (digest != offer.sha256()) {
    throw std::runtime_error(what + ": SHA-256 of the " + std::to_string(offer.bytes().size()) + " bytes is " + digest +
                             ", the offer says " + offer.sha256());
  }
  const fs::path dir = fs::temp_directory_path() / ("isac-agent-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / (digest + ".pt"), tmp = dir / (digest + ".pt.tmp");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(offer.bytes().data()), static_cast<std::streamsize>(offer.bytes().size()));
    if (!out) throw std::runtime_error(what + ": cannot write " + tmp.string());
  }
  fs::rename(tmp, file);
  auto loaded = std::make_unique<LoadedPolicyOffer>();
  loaded->run_id = offer.run_id();
  loaded->from_episode = offer.from_episode();
  loaded->name = offer.name();
  loaded->sha256 = digest;
  loaded->model = std::make_unique<sim::Model>(model);
  BackendSpec spec;
  spec.checkpoint = file.string();
  spec.actions = actions;
  // The backend holds the weights in memory: the file goes once it is read (or refused).
  const auto remove_file = [&] {
    std::error_code ec;
    fs::remove(file, ec);
    fs::remove(dir, ec);  // only when empty
  };
  try {
    loaded->backend = make_policy_backend(spec, *loaded->model);
  } catch (const std::exception& e) {
    remove_file();
    throw std::runtime_error(what + ": " + e.what());
  }
  remove_file();
  return loaded;
}

}  // namespace isac::uav
