// Request checks: what the API refuses before any route runs, so that no request can crash
// the twin and no page of another origin can drive it (docs/api.md, "Requests the API
// refuses"): invalid UTF-8 and NUL bytes in the path, the query or a header (400), a Host that
// is not one of the twin's names (421, against DNS rebinding), an Origin that is not the
// twin's own or an allowed one (403, against cross-site requests), a body of a mutating route
// that is not application/json (415), a query parameter given twice (400). Also the CORS
// headers an allowed origin gets, and the bearer token as RFC 9110 reads it. Internal to
// services/api (it includes httplib.h).
#pragma once

#include <httplib.h>

#include <optional>
#include <string>
#include <vector>

#include "services/api/problem.hpp"

namespace isac::api {

// Whether `text` is well-formed UTF-8 (no overlong forms, no surrogates, at most U+10FFFF).
bool valid_utf8(const std::string& text);

// The names a twin answers to and the origins it serves besides its own.
struct RequestGate {
  // Host names (lowercase, without port or brackets) a request's Host may carry.
  std::vector<std::string> hosts;
  // Origins ("http://name:port", lowercase) other than the twin's own that may send requests;
  // they get CORS headers.
  std::vector<std::string> origins;
};

// The gate of a twin bound to `bound_host`: that address, localhost, 127.0.0.1 and ::1 when it
// is a loopback one, every address of this machine when it is 0.0.0.0 or ::, plus
// `extra_hosts` (--allow-host) and `extra_origins` (--allow-origin).
RequestGate make_request_gate(const std::string& bound_host, const std::vector<std::string>& extra_hosts,
                              const std::vector<std::string>& extra_origins);

// The host name of a Host header ("LocalHost:8080" -> "localhost", "[::1]:80" -> "::1").
std::string host_name_of(const std::string& host_header);

// The problem of a request whose path or headers the API cannot take (invalid UTF-8, a NUL
// byte), or none.
std::optional<Problem> malformed_request(const httplib::Request& req);

// The problem of a query the API cannot take (invalid UTF-8 or a NUL byte in a name or value,
// a parameter given twice, a name not in `known`), titled "invalid query parameter", or none.
std::optional<Problem> bad_query(const httplib::Request& req, const std::vector<std::string>& known);

// The problem of a request from a name (Host, 421) or origin (Origin, 403) the gate does not
// let in, or none.
std::optional<Problem> refused_origin(const httplib::Request& req, const RequestGate& gate);

// Whether the request's Origin is one of the gate's extra origins (it gets CORS headers).
bool allowed_cross_origin(const httplib::Request& req, const RequestGate& gate);

// The problem of a mutating request whose body is not application/json (415), or none: POST
// and PUT always need it, DELETE only when it sends a body.
std::optional<Problem> wrong_content_type(const httplib::Request& req, const std::string& method);

// The token of an "Authorization: Bearer <token>" header (the scheme in any case, RFC 9110);
// none for another scheme or no header.
std::optional<std::string> bearer_token(const std::string& authorization);

}  // namespace isac::api
