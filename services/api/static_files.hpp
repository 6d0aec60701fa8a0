// StaticFiles: the dashboard's bundle (web/dist: index.html and its assets) served by the API
// server at `/` for GET and HEAD. Only regular files inside the folder are served (a path with
// `..`, a hidden segment or a link leading out is a 404); a request when the folder has no
// index.html gets a 404 problem saying how to build the bundle. Internal to services/api (it
// includes httplib.h).
#pragma once

#include <httplib.h>

#include <string>

namespace isac::api {

// The content type of a file, by its extension ("text/html; charset=utf-8" for .html).
std::string static_content_type(const std::string& path);

// Whether `path` is one StaticFiles may answer: not an API route's prefix (/api/, /metrics,
// /livez, /readyz), so those keep their own 404 and 405 problems.
bool is_static_path(const std::string& path);

// Serves the files of one folder.
class StaticFiles {
 public:
  // `dir`: the bundle folder (it may not exist yet: it is looked at per request).
  explicit StaticFiles(std::string dir) : dir_(std::move(dir)) {}

  // Answers GET `req.path` ("/" is index.html) from the folder: the file, or a 404 problem.
  void serve(const httplib::Request& req, httplib::Response& res) const;

  // The folder.
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
};

}  // namespace isac::api
