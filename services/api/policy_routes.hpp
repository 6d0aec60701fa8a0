// The routes of the API's PolicyControl part: GET /api/v1/checkpoints and POST /api/v1/policy
// (services/api/server.cpp dispatches to them).
#pragma once

#include <httplib.h>

#include "services/api/policy_control.hpp"

namespace isac::api {

// GET /api/v1/checkpoints: {"checkpoints": [...]}.
void serve_checkpoints(PolicyControl& policy, httplib::Response& res);
// POST /api/v1/policy {"checkpoint": ID or path (or a training job's id as an integer)}: 202
// with the activation; 400 naming `checkpoint`, 404 for a checkpoint that does not exist, 409
// when it does not fit or no run is live.
void serve_policy(PolicyControl& policy, const httplib::Request& req, httplib::Response& res);

}  // namespace isac::api
