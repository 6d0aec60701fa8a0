#include "services/sim/json_reader.hpp"

#include <cmath>
#include <sstream>

namespace isac::sim {

namespace {

std::string range_text(double min, double max) {
  std::ostringstream out;
  out << "[" << min << ", " << max << "]";
  return out.str();
}

std::string type_name(const nlohmann::json& value) { return value.type_name(); }

}  // namespace

JsonReader::JsonReader(const nlohmann::json& object, std::string path) : object_(&object), path_(std::move(path)) {
  if (!object.is_object()) {
    throw ConfigError((path_.empty() ? std::string("document") : path_) + ": expected an object, got " +
                      type_name(object));
  }
}

std::string JsonReader::key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

bool JsonReader::has(const std::string& key) const { return object_->contains(key); }

const nlohmann::json& JsonReader::require(const std::string& key) {
  auto it = object_->find(key);
  if (it == object_->end()) throw ConfigError(key_path(key) + ": missing required key");
  consumed_.insert(key);
  return *it;
}

const nlohmann::json& JsonReader::raw(const std::string& key) { return require(key); }

double JsonReader::number(const std::string& key, double min, double max) {
  const auto& value = require(key);
  if (!value.is_number()) {
    throw ConfigError(key_path(key) + ": expected a number in " + range_text(min, max) + ", got " + type_name(value));
  }
  const double x = value.get<double>();
  if (!std::isfinite(x) || x < min || x > max) {
    std::ostringstream out;
    out << key_path(key) << " = " << x << " is out of range " << range_text(min, max);
    throw ConfigError(out.str());
  }
  return x;
}

double JsonReader::number_or(const std::string& key, double fallback, double min, double max) {
  return has(key) ? number(key, min, max) : fallback;
}

int JsonReader::integer(const std::string& key, int min, int max) {
  const auto& value = require(key);
  if (!value.is_number_integer() &&
      !(value.is_number_float() && std::floor(value.get<double>()) == value.get<double>())) {
    throw ConfigError(key_path(key) + ": expected an integer in " + range_text(min, max) + ", got " +
                      (value.is_number() ? value.dump() : type_name(value)));
  }
  const double x = value.get<double>();
  if (x < min || x > max) {
    std::ostringstream out;
    out << key_path(key) << " = " << x << " is out of range " << range_text(min, max);
    throw ConfigError(out.str());
  }
  return static_cast<int>(x);
}

int JsonReader::integer_or(const std::string& key, int fallback, int min, int max) {
  return has(key) ? integer(key, min, max) : fallback;
}

std::string JsonReader::text(const std::string& key, const std::vector<std::string>& allowed) {
  const auto& value = require(key);
  if (!value.is_string()) throw ConfigError(key_path(key) + ": expected a string, got " + type_name(value));
  const auto s = value.get<std::string>();
  if (!allowed.empty()) {
    bool ok = false;
    for (const auto& a : allowed) ok = ok || a == s;
    if (!ok) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw ConfigError(key_path(key) + " = \"" + s + "\" is not one of {" + list + "}");
    }
  }
  return s;
}

std::string JsonReader::text_or(const std::string& key, const std::string& fallback,
                                const std::vector<std::string>& allowed) {
  return has(key) ? text(key, allowed) : fallback;
}

std::vector<double> JsonReader::numbers(const std::string& key, double min, double max, size_t min_len,
                                        size_t max_len) {
  const auto& value = require(key);
  if (!value.is_array()) throw ConfigError(key_path(key) + ": expected an array, got " + type_name(value));
  if (value.size() < min_len || value.size() > max_len) {
    throw ConfigError(key_path(key) + ": expected " + std::to_string(min_len) + " to " + std::to_string(max_len) +
                      " entries, got " + std::to_string(value.size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < value.size(); ++i) {
    const auto& v = value[i];
    const std::string where = key_path(key) + "[" + std::to_string(i) + "]";
    if (!v.is_number()) throw ConfigError(where + ": expected a number, got " + type_name(v));
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < min || x > max) {
      std::ostringstream out_msg;
      out_msg << where << " = " << x << " is out of range " << range_text(min, max);
      throw ConfigError(out_msg.str());
    }
    out.push_back(x);
  }
  return out;
}

JsonReader JsonReader::object(const std::string& key) { return JsonReader(require(key), key_path(key)); }

std::vector<JsonReader> JsonReader::objects(const std::string& key, size_t min_len, size_t max_len) {
  const auto& value = require(key);
  if (!value.is_array()) throw ConfigError(key_path(key) + ": expected an array, got " + type_name(value));
  if (value.size() < min_len || value.size() > max_len) {
    throw ConfigError(key_path(key) + ": expected " + std::to_string(min_len) + " to " + std::to_string(max_len) +
                      " entries, got " + std::to_string(value.size()));
  }
  std::vector<JsonReader> out;
  for (size_t i = 0; i < value.size(); ++i) {
    out.emplace_back(value[i], key_path(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

void JsonReader::finish() const {
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    if (!consumed_.count(it.key())) {
      throw ConfigError(key_path(it.key()) + ": unknown key");
    }
  }
}

}  // namespace isac::sim
