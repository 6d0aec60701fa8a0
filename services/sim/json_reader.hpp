// JsonReader: strict, path-aware reading of JSON objects for validated configs.
// Every accessor names the full key path ("uav.speed_mps") and the allowed range in its
// error, and finish() rejects keys that were never read, so typos cannot pass silently.
// read_json_file is the one way a JSON file is read: one document, no duplicate keys, every
// number a finite double, at most kMaxJsonDepth levels deep, each error naming the file (and
// line and column, or the key).
#pragma once

#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace isac::sim {

// Thrown for any invalid configuration or input document; what() names the key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads the one JSON document in file `path`. Throws ConfigError naming the path for a missing,
// unreadable or directory path, malformed JSON and content after the document (with line and
// column), a duplicate key (naming it), a number too large for a double (naming its field) and
// nesting deeper than kMaxJsonDepth (naming the limit).
nlohmann::json read_json_file(const std::string& path);

// Most levels of nested objects and arrays any JSON input may have (HTTP bodies, config files,
// checkpoint metadata, DDS-carried JSON): deeper documents are refused while they are parsed,
// before anything recurses over them (nlohmann's dump does).
inline constexpr size_t kMaxJsonDepth = 64;

// The same checks for a document already in memory; `source` names it in errors ("stdin").
nlohmann::json parse_json_text(const std::string& text, const std::string& source);

// Reads one JSON object, remembering which keys were consumed.
class JsonReader {
 public:
  // `path` is the dotted prefix used in error messages ("" for the document root).
  JsonReader(const nlohmann::json& object, std::string path);

  // Required number in [min, max].
  double number(const std::string& key, double min, double max);
  // Optional number in [min, max], `fallback` when absent.
  double number_or(const std::string& key, double fallback, double min, double max);
  // Required integer in [min, max].
  int integer(const std::string& key, int min, int max);
  // Optional integer in [min, max].
  int integer_or(const std::string& key, int fallback, int min, int max);
  // Required string, one of `allowed` (any string when `allowed` is empty).
  std::string text(const std::string& key, const std::vector<std::string>& allowed = {});
  // Optional string, one of `allowed`.
  std::string text_or(const std::string& key, const std::string& fallback,
                      const std::vector<std::string>& allowed = {});
  // Required array of numbers, each in [min, max], length in [min_len, max_len].
  std::vector<double> numbers(const std::string& key, double min, double max, size_t min_len, size_t max_len);
  // Required nested object.
  JsonReader object(const std::string& key);
  // Required array of objects, length in [min_len, max_len].
  std::vector<JsonReader> objects(const std::string& key, size_t min_len, size_t max_len);
  // True when the key is present.
  bool has(const std::string& key) const;
  // Raw access to a present key (marks it consumed), for sections owned by other modules.
  const nlohmann::json& raw(const std::string& key);
  // Fails on the first key that was present but never consumed, listing the keys this object
  // was asked for.
  void finish() const;
  // Dotted path of `key` under this object.
  std::string key_path(const std::string& key) const;

 private:
  const nlohmann::json& require(const std::string& key);
  const nlohmann::json* object_;
  std::string path_;
  std::set<std::string> consumed_;
  // Every key asked for (read or tested), in the order first asked: the allowed keys.
  mutable std::vector<std::string> asked_;
  // Records `key` in asked_.
  void ask(const std::string& key) const;
};

}  // namespace isac::sim
