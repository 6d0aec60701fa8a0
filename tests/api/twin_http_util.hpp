// What the end-to-end API tests (a real isac-twin --http) share: polling for a condition, the
// port of the twin's "HTTP API on" line, and a GET as JSON. Waits only bound a hang; no test
// asserts a wall-clock time.
#pragma once

#include <httplib.h>

#include <chrono>
#include <regex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/support/eventually.hpp"
#include "tests/support/twin_test_util.hpp"

namespace isac::twin::testing {

// Polls `done` every 20 ms for up to `limit`; true when it held.
template <class Pred>
bool eventually(Pred done, std::chrono::milliseconds limit = std::chrono::seconds(60)) {
  return isac::test_support::eventually(done, limit, std::chrono::milliseconds(20));
}

// The port of the twin's "HTTP API on http://127.0.0.1:PORT" line, once it is logged (0 when
// it never is).
inline int wait_for_http_port(const Process& twin) {
  std::smatch url;
  const std::regex url_line("HTTP API on http://127\\.0\\.0\\.1:([0-9]+)");
  std::string err;
  if (!eventually([&] {
        err = twin.err();
        return std::regex_search(err, url, url_line);
      })) {
    return 0;
  }
  return std::stoi(url[1].str());
}

// The JSON body of GET `path` (null when the request failed or was not 200).
inline nlohmann::json get_json(httplib::Client& client, const std::string& path) {
  auto r = client.Get(path.c_str());
  if (!r || r->status != 200) return nullptr;
  return nlohmann::json::parse(r->body);
}

}  // namespace isac::twin::testing
