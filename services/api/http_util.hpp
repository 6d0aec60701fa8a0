// HTTP helpers shared by the API's route files (server.cpp and the part files: jobs, stream,
// policy): answering JSON or problem+json, reading a JSON body, and checked integer fields and
// query parameters. Internal to services/api (it includes httplib.h; keep it out of headers
// that programs include).
#pragma once

#include <httplib.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/api/problem.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::api {

// A bad query parameter or path segment: a 400 titled `title` ("invalid query parameter",
// "invalid path parameter") rather than "invalid request body".
class ParameterError : public sim::ConfigError {
 public:
  ParameterError(const std::string& message, std::string title) : sim::ConfigError(message), title_(std::move(title)) {}
  // The problem's title.
  const std::string& title() const { return title_; }

 private:
  std::string title_;
};

// Writes `problem` as the answer (text that is not UTF-8 is written with U+FFFD in its place:
// an answer never fails to serialise).
void answer_problem(httplib::Response& res, const Problem& problem);

// Writes `body` as a JSON answer with `status`.
void answer_json(httplib::Response& res, const nlohmann::json& body, int status = 200);

// The JSON object body of a mutating request; throws sim::ConfigError for an empty, malformed
// or non-object body.
nlohmann::json json_body(const httplib::Request& req);

// `value` as an integer in [min, max], named `field` in the error; throws sim::ConfigError.
uint64_t unsigned_field(const nlohmann::json& value, const std::string& field, uint64_t min, uint64_t max);

// A query parameter's text as an integer in [min, max]; throws ParameterError naming it.
uint64_t unsigned_param(const std::string& text, const std::string& name, uint64_t min, uint64_t max);

// Rejects the keys of `body` other than `known`; throws sim::ConfigError naming the first.
void only_keys(const nlohmann::json& body, const std::vector<std::string>& known, const std::string& prefix = "");

// The {id} segment of `path` after `prefix` ("/api/v1/training/" + "17" -> "17"), as an
// integer in [1, 2^63-1]; throws ParameterError naming `name` for anything else.
int64_t path_id(const std::string& path, const std::string& prefix, const std::string& name);

}  // namespace isac::api
