#include "services/api/problem.hpp"

#include <cctype>

namespace isac::api {

namespace {

// True when `text` looks like a dotted config key ("a.b_c", "targets.models[0].rcs_dbsm").
bool looks_like_key(const std::string& text) {
  if (text.empty()) return false;
  for (char c : text) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '.' && c != '[' && c != ']') return false;
  }
  return true;
}

}  // namespace

const char* status_title(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    case 413:
      return "Content Too Large";
    case 415:
      return "Unsupported Media Type";
    case 421:
      return "Misdirected Request";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 503:
      return "Service Unavailable";
    case 507:
      return "Insufficient Storage";
    default:
      return status >= 500 ? "Internal Server Error" : "Error";
  }
}

nlohmann::json to_json(const Problem& p) {
  nlohmann::json j = {{"type", "about:blank"},
                      {"title", p.title.empty() ? std::string(status_title(p.status)) : p.title},
                      {"status", p.status},
                      {"detail", p.detail}};
  if (!p.field.empty()) j["field"] = p.field;
  if (!p.allowed.empty()) j["allowed"] = p.allowed;
  return j;
}

Problem bad_field_problem(const std::string& message, const std::string& title) {
  Problem p{400, title, message, "", ""};
  // The message may start with an origin ("request body: ..."): the key is the first
  // key-looking segment, cut at " = " or " is ", before ": " (or the end).
  std::string rest = message;
  while (p.field.empty() && !rest.empty()) {
    const size_t colon = rest.find(": ");
    std::string head = rest.substr(0, colon);
    for (const char* cut : {" = ", " is "}) {
      const size_t at = head.find(cut);
      if (at != std::string::npos) head = head.substr(0, at);
    }
    if (looks_like_key(head) && head != "document") p.field = head;
    if (colon == std::string::npos) break;
    if (p.field.empty()) rest = rest.substr(colon + 2);
  }
  if (p.field.empty()) return p;
  for (const char* lead : {"expected ", "out of range "}) {
    const size_t at = rest.find(lead);
    if (at == std::string::npos) continue;
    std::string allowed = rest.substr(at + std::string(lead).size());
    const size_t got = allowed.find(", got");
    if (got != std::string::npos) allowed = allowed.substr(0, got);
    if (!allowed.empty() && allowed.back() == ')' && allowed.find('(') == std::string::npos) allowed.pop_back();
    p.allowed = allowed;
    break;
  }
  return p;
}

}  // namespace isac::api
