// HTTP helpers shared by the API's route files (server.cpp and the part files: jobs, stream,
// policy): answering JSON or problem+json, reading a JSON body, and checked integer fields and
// query parameters. Internal to services/api (it includes httplib.h; keep it out of headers
// that programs include).
#pragma once

#include <httplib.h>

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/api/problem.hpp"

namespace isac::api {

// Writes `problem` as the answer.
void answer_problem(httplib::Response& res, const Problem& problem);

// Writes `body` as a JSON answer with `status`.
void answer_json(httplib::Response& res, const nlohmann::json& body, int status = 200);

// The JSON object body of a mutating request; throws sim::ConfigError for an empty, malformed
// or non-object body.
nlohmann::json json_body(const httplib::Request& req);

// `value` as an integer in [min, max], named `field` in the error; throws sim::ConfigError.
uint64_t unsigned_field(const nlohmann::json& value, const std::string& field, uint64_t min, uint64_t max);

// A query parameter's text as an integer in [min, max]; throws sim::ConfigError naming it.
uint64_t unsigned_param(const std::string& text, const std::string& name, uint64_t min, uint64_t max);

// Rejects the keys of `body` other than `known`; throws sim::ConfigError naming the first.
void only_keys(const nlohmann::json& body, const std::vector<std::string>& known, const std::string& prefix = "");

// The {id} segment of `path` after `prefix` ("/api/v1/training/" + "17" -> "17"), as an
// integer in [1, 2^63-1]; throws sim::ConfigError naming `name` for anything else.
int64_t path_id(const std::string& path, const std::string& prefix, const std::string& name);

}  // namespace isac::api
