#include "services/sim/json_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace isac::sim {

namespace {

// "line L, column C" of 1-based byte position `byte` in `text`.
std::string line_and_column(const std::string& text, size_t byte) {
  const size_t end = std::min(byte > 0 ? byte - 1 : 0, text.size());
  size_t line = 1, column = 1;
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// nlohmann's message without its "[json.exception...] parse error at ...: " prefix.
std::string parse_error_detail(const std::string& what) {
  const size_t bracket = what.find("] ");
  const size_t colon = what.find(": ", bracket == std::string::npos ? 0 : bracket);
  return colon == std::string::npos ? what : what.substr(colon + 2);
}

// Tracks where the parser is (for messages) and rejects duplicate keys while it parses.
class StrictParseTracker {
 public:
  explicit StrictParseTracker(std::string source) : source_(std::move(source)) {}

  // nlohmann's parser callback: follows the position, throws on a duplicate key, keeps everything.
  bool on_event(nlohmann::json::parse_event_t event, const nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    switch (event) {
      case Event::object_start:
      case Event::array_start:
        if (frames_.size() >= kMaxJsonDepth) {
          throw ConfigError(source_ + ": nested deeper than the limit of " + std::to_string(kMaxJsonDepth) +
                            " levels of objects and arrays");
        }
        frames_.push_back({event == Event::array_start, 0, "", {}});
        break;
      case Event::key: {
        Frame& top = frames_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second) {
          const std::string where = frames_.size() == 1 ? "the document root" : container_path();
          throw ConfigError(source_ + ": duplicate key \"" + top.key + "\" in " + where);
        }
        break;
      }
      case Event::object_end:
      case Event::array_end:
        frames_.pop_back();
        value_done();
        break;
      case Event::value:
        value_done();
        break;
    }
    return true;
  }

  // Dotted path of the value being parsed ("comm.carrier_hz", "base_stations[2].x_m").
  std::string value_path() const {
    std::string path;
    for (const auto& f : frames_) {
      if (f.array) {
        path += '[';
        path += std::to_string(f.index);
        path += ']';
      } else {
        if (!path.empty()) path += '.';
        path += f.key;
      }
    }
    return path.empty() ? "the document root" : path;
  }

 private:
  // One open object or array: the index or key being parsed, and an object's keys so far.
  struct Frame {
    bool array;
    size_t index;
    std::string key;
    std::set<std::string> keys;
  };

  // Path of the innermost container (for a duplicate key: the object that holds it).
  std::string container_path() const {
    StrictParseTracker outer(source_);
    outer.frames_.assign(frames_.begin(), frames_.end() - 1);
    return outer.value_path();
  }

  // A value is complete: an enclosing array moves on to its next index.
  void value_done() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }

  std::string source_;
  std::vector<Frame> frames_;
};

std::string range_text(double min, double max) {
  std::ostringstream out;
  out << "[" << min << ", " << max << "]";
  return out.str();
}

std::string type_name(const nlohmann::json& value) { return value.type_name(); }

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  StrictParseTracker tracker(source);
  try {
    return nlohmann::json::parse(text, [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
      return tracker.on_event(event, parsed);
    });
  } catch (const nlohmann::json::parse_error& e) {
    const std::string where = line_and_column(text, e.byte);
    // A complete document before the failing position means the failure is trailing content.
    const size_t prefix = std::min(e.byte > 0 ? e.byte - 1 : 0, text.size());
    if (nlohmann::json::accept(text.substr(0, prefix))) {
      throw ConfigError(source + ": unexpected content after the JSON document at " + where);
    }
    throw ConfigError(source + ": malformed JSON at " + where + ": " + parse_error_detail(e.what()));
  } catch (const nlohmann::json::out_of_range& e) {
    // The only range error of the parser: a number that does not fit a double.
    const std::string what = e.what();
    const size_t open = what.find('\''), close = what.rfind('\'');
    const std::string number = open < close ? " " + what.substr(open + 1, close - open - 1) : "";
    throw ConfigError(source + ": " + tracker.value_path() + ": number" + number + " is too large for a double");
  }
}

nlohmann::json read_json_file(const std::string& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw ConfigError(path + ": is a directory, expected a JSON file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file (" + std::strerror(errno) + ")");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ConfigError(path + ": cannot read file");
  return parse_json_text(text, path);
}

JsonReader::JsonReader(const nlohmann::json& object, std::string path) : object_(&object), path_(std::move(path)) {
  if (!object.is_object()) {
    throw ConfigError((path_.empty() ? std::string("document") : path_) + ": expected an object, got " +
                      type_name(object));
  }
}

std::string JsonReader::key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

void JsonReader::ask(const std::string& key) const {
  if (std::find(asked_.begin(), asked_.end(), key) == asked_.end()) asked_.push_back(key);
}

bool JsonReader::has(const std::string& key) const {
  ask(key);
  return object_->contains(key);
}

const nlohmann::json& JsonReader::require(const std::string& key) {
  ask(key);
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
      std::string allowed;
      for (const auto& k : asked_) allowed += (allowed.empty() ? "" : ", ") + k;
      throw ConfigError(key_path(it.key()) + ": unknown key" +
                        (allowed.empty() ? std::string() : " (expected one of " + allowed + ")"));
    }
  }
}

}  // namespace isac::sim
