#include "services/api/http_util.hpp"

#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::api {

namespace {

// A decimal text as an integer in [min, max], named `name`; throws sim::ConfigError.
uint64_t unsigned_field_text(const std::string& text, const std::string& name, uint64_t min, uint64_t max) {
  const std::string range = "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (text.empty() || text.size() > 20 || text.find_first_not_of("0123456789") != std::string::npos) {
    throw sim::ConfigError(name + " = " + text.substr(0, 40) + ": expected " + range);
  }
  if (text.size() == 20 && text > "18446744073709551615") {
    throw sim::ConfigError(name + " = " + text + ": expected " + range);
  }
  const unsigned long long v = std::stoull(text);
  if (v < min || v > max) throw sim::ConfigError(name + " = " + text + ": expected " + range);
  return v;
}

}  // namespace

void answer_problem(httplib::Response& res, const Problem& problem) {
  res.status = problem.status;
  res.set_content(to_json(problem).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), kProblemContentType);
}

void answer_json(httplib::Response& res, const nlohmann::json& body, int status) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "application/json");
}

uint64_t unsigned_field(const nlohmann::json& value, const std::string& field, uint64_t min, uint64_t max) {
  const std::string range = "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (value.is_number_unsigned()) {
    const uint64_t v = value.get<uint64_t>();
    if (v >= min && v <= max) return v;
  } else if (value.is_number_integer()) {
    const int64_t v = value.get<int64_t>();
    if (v >= 0 && static_cast<uint64_t>(v) >= min && static_cast<uint64_t>(v) <= max) return static_cast<uint64_t>(v);
  }
  throw sim::ConfigError(field + " = " + value.dump().substr(0, 60) + ": expected " + range);
}

uint64_t unsigned_param(const std::string& text, const std::string& name, uint64_t min, uint64_t max) {
  try {
    return unsigned_field_text(text, name, min, max);
  } catch (const sim::ConfigError& e) {
    throw ParameterError(e.what(), "invalid query parameter");
  }
}

int64_t path_id(const std::string& path, const std::string& prefix, const std::string& name) {
  const std::string text = path.substr(prefix.size());
  try {
    return static_cast<int64_t>(unsigned_field_text(text, name, 1, 9223372036854775807ULL));
  } catch (const sim::ConfigError& e) {
    throw ParameterError(e.what(), "invalid path parameter");
  }
}

nlohmann::json json_body(const httplib::Request& req) {
  if (req.body.empty()) throw sim::ConfigError("request body: empty, expected a JSON object");
  nlohmann::json body = sim::parse_json_text(req.body, "request body");
  if (!body.is_object())
    throw sim::ConfigError("request body: expected a JSON object, got " + body.dump().substr(0, 40));
  return body;
}

void only_keys(const nlohmann::json& body, const std::vector<std::string>& known, const std::string& prefix) {
  for (const auto& [key, value] : body.items()) {
    bool ok = false;
    for (const std::string& k : known) ok = ok || k == key;
    if (ok) continue;
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    throw sim::ConfigError(prefix + key + ": unknown key (expected one of " + list + ")");
  }
}

}  // namespace isac::api
