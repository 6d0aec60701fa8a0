#include "python/src/overrides.hpp"

#include <cctype>

#include "services/scenario/validated_config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::python {

namespace {

// One step of a dotted key: an object member, or (index >= 0) a list entry.
struct KeyPart {
  std::string member;
  long index = -1;
};

// Splits "a.b[2].c" into a, b, [2], c; throws on an empty part or a malformed index.
std::vector<KeyPart> split_key(const std::string& key) {
  std::vector<KeyPart> parts;
  std::string current;
  const auto bad = [&] { return sim::ConfigError("overrides: \"" + key + "\": expected a dotted config key"); };
  for (size_t i = 0; i < key.size(); ++i) {
    const char c = key[i];
    if (c == '.' || c == '[') {
      if (!current.empty())
        parts.push_back({current, -1});
      else if (c == '.' && (parts.empty() || parts.back().index < 0))
        throw bad();
      current.clear();
      if (c == '[') {
        const size_t close = key.find(']', i);
        if (close == std::string::npos || close == i + 1) throw bad();
        long index = 0;
        for (size_t d = i + 1; d < close; ++d) {
          if (!std::isdigit(static_cast<unsigned char>(key[d]))) throw bad();
          index = index * 10 + (key[d] - '0');
          if (index > 1000000) throw bad();
        }
        parts.push_back({"", index});
        i = close;
      }
    } else {
      current += c;
    }
  }
  if (!current.empty())
    parts.push_back({current, -1});
  else if (parts.empty() || key.back() == '.')
    throw bad();
  return parts;
}

}  // namespace

void apply_override(nlohmann::json& document, const std::string& key, const nlohmann::json& value) {
  nlohmann::json* node = &document;
  std::string at;
  for (const KeyPart& part : split_key(key)) {
    if (part.index < 0) {
      if (node->is_null()) *node = nlohmann::json::object();
      if (!node->is_object()) throw sim::ConfigError(at + ": expected an object (overrides \"" + key + "\")");
      node = &(*node)[part.member];
      at += (at.empty() ? "" : ".") + part.member;
    } else {
      at.append(1, '[').append(std::to_string(part.index)).append(1, ']');
      if (!node->is_array() || part.index >= static_cast<long>(node->size())) {
        throw sim::ConfigError(at + ": no such list entry (overrides \"" + key + "\")");
      }
      node = &(*node)[static_cast<size_t>(part.index)];
    }
  }
  *node = value;
}

nlohmann::json merge_overrides(nlohmann::json document, const std::string& origin,
                               const std::vector<Override>& overrides) {
  try {
    for (const auto& [key, value] : overrides) apply_override(document, key, value);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(origin + ": " + e.what());
  }
  return document;
}

sim::Config parse_config_with_overrides(nlohmann::json document, const std::string& origin,
                                        const std::vector<Override>& overrides) {
  sim::Config config;
  document = merge_overrides(std::move(document), origin, overrides);
  try {
    config = sim::parse_config(document);
  } catch (const sim::ConfigError& e) {
    throw sim::ConfigError(origin + ": " + e.what());
  }
  scenario::validate_whole_config(config, origin);
  return config;
}

sim::Config load_config_with_overrides(const std::string& path, const std::vector<Override>& overrides) {
  return parse_config_with_overrides(sim::read_json_file(path), path, overrides);
}

}  // namespace isac::python
