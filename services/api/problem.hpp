// Problem: the API's errors as RFC 9457 problem details (application/problem+json): type,
// title, status, detail, and for a bad field its dotted key (`field`, as the config
// validator names it) and what it may be (`allowed`).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace isac::api {

// The content type of every error answer.
inline constexpr const char* kProblemContentType = "application/problem+json";

// One problem.
struct Problem {
  int status = 500;
  // Short, the same for every problem of this status and kind.
  std::string title;
  // What exactly went wrong.
  std::string detail;
  // The bad field's dotted key and what it may be (empty when not about one field).
  std::string field, allowed;
};

// The problem as its JSON document (type is "about:blank" or a project URI by status).
nlohmann::json to_json(const Problem& problem);

// A 400 from a validator message such as "episode.max_steps = 0: expected an integer in [1,
// 100000]" or "policy.x: unknown key (expected one of a, b)": field and allowed taken from it.
Problem bad_field_problem(const std::string& message, const std::string& title = "invalid request body");

// The standard reason phrase of an HTTP status ("Not Found").
const char* status_title(int status);

}  // namespace isac::api
