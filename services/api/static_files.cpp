#include "services/api/static_files.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "services/api/http_util.hpp"

namespace isac::api {

namespace fs = std::filesystem;

namespace {

// How to get a bundle, for the 404 of a folder without one.
constexpr const char* kBuildHint =
    "build it with scripts/build (needs node and npm: scripts/setup installs them) or "
    "`cd web && npm ci && npm run build`, or point isac-twin --web DIR at a built bundle";

// Whether `text` ends with `suffix`.
bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Whether `inner` (canonical) lies inside `outer` (canonical).
bool inside(const fs::path& inner, const fs::path& outer) {
  auto o = outer.begin(), i = inner.begin();
  for (; o != outer.end(); ++o, ++i) {
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

std::string static_content_type(const std::string& path) {
  static const std::pair<const char*, const char*> kTypes[] = {{".html", "text/html; charset=utf-8"},
                                                               {".js", "text/javascript; charset=utf-8"},
                                                               {".css", "text/css; charset=utf-8"},
                                                               {".json", "application/json"},
                                                               {".svg", "image/svg+xml"},
                                                               {".png", "image/png"},
                                                               {".ico", "image/x-icon"},
                                                               {".map", "application/json"},
                                                               {".txt", "text/plain; charset=utf-8"},
                                                               {".woff2", "font/woff2"}};
  for (const auto& [extension, type] : kTypes) {
    if (ends_with(path, extension)) return type;
  }
  return "application/octet-stream";
}

bool is_static_path(const std::string& path) {
  if (path.empty() || path.front() != '/') return false;
  for (const char* api : {"/api/", "/api", "/metrics", "/livez", "/readyz"}) {
    const std::string prefix = api;
    if (path == prefix || (prefix.back() == '/' && path.rfind(prefix, 0) == 0)) return false;
  }
  return true;
}

void StaticFiles::serve(const httplib::Request& req, httplib::Response& res) const {
  std::error_code ec;
  const fs::path root = fs::canonical(dir_, ec);
  if (ec || !fs::is_regular_file(root / "index.html", ec)) {
    return answer_problem(
        res, {404, "dashboard not built",
              "the dashboard bundle is missing: no index.html in " + dir_ + " (--web); " + kBuildHint, "", ""});
  }
  const std::string relative = req.path == "/" ? "index.html" : req.path.substr(1);
  // No "..", no hidden files, no empty segments: only plain paths below the folder.
  bool plain = !relative.empty() && relative.back() != '/';
  std::stringstream segments(relative);
  for (std::string segment; plain && std::getline(segments, segment, '/');) {
    if (segment.empty() || segment.front() == '.') plain = false;
  }
  const fs::path file = fs::canonical(root / relative, ec);
  if (!plain || ec || !inside(file, root) || !fs::is_regular_file(file, ec)) {
    return answer_problem(res, {404, "", "no file " + req.path + " in the dashboard bundle (" + dir_ + ")", "", ""});
  }
  std::ifstream in(file, std::ios::binary);
  if (!in.is_open()) return answer_problem(res, {500, "", "cannot read " + file.string(), "", ""});
  std::ostringstream body;
  body << in.rdbuf();
  // The page asks again each load (a rebuilt bundle is seen at once); its assets are small.
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_content(body.str(), static_content_type(file.string()));
}

}  // namespace isac::api
