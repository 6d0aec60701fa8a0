#include "services/api/request_checks.hpp"

#include <ifaddrs.h>

#include <algorithm>
#include <cctype>
#include <map>

#include <arpa/inet.h>
#include <netinet/in.h>

namespace isac::api {

namespace {

// `text` in lowercase (ASCII).
std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text;
}

// Whether `list` holds `item`.
bool holds(const std::vector<std::string>& list, const std::string& item) {
  return std::find(list.begin(), list.end(), item) != list.end();
}

// Every address of this machine's interfaces, as text ("192.168.1.4", "fe80::1").
std::vector<std::string> own_addresses() {
  std::vector<std::string> list;
  ifaddrs* all = nullptr;
  if (getifaddrs(&all) != 0) return list;
  for (const ifaddrs* a = all; a; a = a->ifa_next) {
    if (!a->ifa_addr) continue;
    char text[INET6_ADDRSTRLEN] = {};
    if (a->ifa_addr->sa_family == AF_INET) {
      inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr, text, sizeof text);
    } else if (a->ifa_addr->sa_family == AF_INET6) {
      inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(a->ifa_addr)->sin6_addr, text, sizeof text);
    } else {
      continue;
    }
    if (text[0] && !holds(list, text)) list.push_back(text);
  }
  freeifaddrs(all);
  return list;
}

// A 400 about the request's bytes (never echoing them: they are what is wrong).
Problem bytes_problem(const std::string& where, const std::string& what) {
  return {400, "invalid request", where + " holds " + what, "", ""};
}

// The first of a header's bytes problems, or none.
std::optional<std::string> bad_bytes(const std::string& text) {
  if (text.find('\0') != std::string::npos) return std::string("a NUL byte");
  if (!valid_utf8(text)) return std::string("invalid UTF-8");
  return std::nullopt;
}

}  // namespace

bool valid_utf8(const std::string& text) {
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      ++i;
      continue;
    }
    size_t len = 0;
    unsigned char lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;  // no overlong forms
      if (c == 0xED) hi = 0x9F;  // no surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;  // no overlong forms
      if (c == 0xF4) hi = 0x8F;  // at most U+10FFFF
    } else {
      return false;
    }
    if (i + len > n || s[i + 1] < lo || s[i + 1] > hi) return false;
    for (size_t k = 2; k < len; ++k) {
      if (s[i + k] < 0x80 || s[i + k] > 0xBF) return false;
    }
    i += len;
  }
  return true;
}

RequestGate make_request_gate(const std::string& bound_host, const std::vector<std::string>& extra_hosts,
                              const std::vector<std::string>& extra_origins) {
  RequestGate gate;
  const std::string bound = lower(host_name_of(bound_host));
  gate.hosts = {bound, "localhost"};
  if (bound == "127.0.0.1" || bound == "::1" || bound == "localhost") {
    for (const char* loopback : {"127.0.0.1", "::1"}) gate.hosts.push_back(loopback);
  }
  if (bound == "0.0.0.0" || bound == "::") {
    for (const std::string& a : own_addresses()) gate.hosts.push_back(lower(a));
  }
  for (const std::string& h : extra_hosts) gate.hosts.push_back(lower(host_name_of(h)));
  for (const std::string& o : extra_origins) {
    std::string origin = lower(o);
    while (!origin.empty() && origin.back() == '/') origin.pop_back();
    gate.origins.push_back(origin);
  }
  return gate;
}

std::string host_name_of(const std::string& host_header) {
  std::string h = host_header;
  while (!h.empty() && (h.back() == ' ' || h.back() == '\t')) h.pop_back();
  h.erase(0, h.find_first_not_of(" \t"));
  if (!h.empty() && h.front() == '[') {
    const size_t close = h.find(']');
    return lower(close == std::string::npos ? h.substr(1) : h.substr(1, close - 1));
  }
  const size_t colon = h.find(':');
  // One colon: name:port; more: a bare IPv6 address (as --http's host is given).
  if (colon != std::string::npos && h.find(':', colon + 1) == std::string::npos) h = h.substr(0, colon);
  return lower(h);
}

std::optional<Problem> malformed_request(const httplib::Request& req) {
  if (const auto what = bad_bytes(req.path)) return bytes_problem("the path", *what);
  for (const auto& [name, value] : req.headers) {
    if (const auto what = bad_bytes(name)) return bytes_problem("a header name", *what);
    if (const auto what = bad_bytes(value)) return bytes_problem("header " + name, *what);
  }
  return std::nullopt;
}

std::optional<Problem> bad_query(const httplib::Request& req, const std::vector<std::string>& known) {
  const std::string title = "invalid query parameter";
  std::map<std::string, int> seen;
  for (const auto& [name, value] : req.params) {
    if (const auto what = bad_bytes(name))
      return Problem{400, title, "a query parameter's name holds " + *what, "", ""};
    if (const auto what = bad_bytes(value)) {
      return Problem{400, title, name + ": the value holds " + *what, name, ""};
    }
    if (++seen[name] == 2) {
      return Problem{400, title, name + ": query parameter given twice (give each at most once)", name, ""};
    }
    if (!holds(known, name)) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      return Problem{400, title,
                     name + ": unknown query parameter" +
                         (list.empty() ? std::string(" (this route takes none)") : " (expected one of " + list + ")"),
                     name, list.empty() ? "" : "one of " + list};
    }
  }
  return std::nullopt;
}

std::optional<Problem> refused_origin(const httplib::Request& req, const RequestGate& gate) {
  const bool has_host = req.has_header("Host");
  const std::string host = req.get_header_value("Host");
  // No Host at all (HTTP/1.0, a health probe) names no other site: nothing to rebind.
  if (has_host && !holds(gate.hosts, host_name_of(host))) {
    return Problem{421, "wrong host",
                   "Host " + host.substr(0, 100) +
                       " is not a name of this twin (its bound address, localhost, or one given with --allow-host)",
                   "", ""};
  }
  if (!req.has_header("Origin")) return std::nullopt;
  std::string origin = lower(req.get_header_value("Origin"));
  if (has_host && origin == "http://" + lower(host)) return std::nullopt;
  if (holds(gate.origins, origin)) return std::nullopt;
  return Problem{
      403, "origin not allowed",
      "Origin " + origin.substr(0, 100) + " is neither this twin's own origin nor one given with --allow-origin", "",
      ""};
}

bool allowed_cross_origin(const httplib::Request& req, const RequestGate& gate) {
  return req.has_header("Origin") && holds(gate.origins, lower(req.get_header_value("Origin")));
}

std::optional<Problem> wrong_content_type(const httplib::Request& req, const std::string& method) {
  if (method != "POST" && method != "PUT" && method != "PATCH" && method != "DELETE") return std::nullopt;
  if (method == "DELETE" && req.body.empty() && !req.has_header("Content-Type")) return std::nullopt;
  std::string type = lower(req.get_header_value("Content-Type"));
  type = type.substr(0, type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.pop_back();
  if (type == "application/json") return std::nullopt;
  return Problem{415, "",
                 method + " " + req.path + " takes an application/json body (Content-Type: " +
                     (type.empty() ? std::string("none") : type.substr(0, 60)) + ")",
                 "", ""};
}

std::optional<std::string> bearer_token(const std::string& authorization) {
  const size_t space = authorization.find(' ');
  if (space == std::string::npos || lower(authorization.substr(0, space)) != "bearer") return std::nullopt;
  const size_t start = authorization.find_first_not_of(' ', space);
  if (start == std::string::npos) return std::string();
  return authorization.substr(start);
}

}  // namespace isac::api
