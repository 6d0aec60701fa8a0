// The routes of training and evaluation jobs (POST/GET /api/v1/training, GET/DELETE
// /api/v1/training/{id}, POST /api/v1/evaluations, GET /api/v1/evaluations/{id}): they parse
// and range-check the bodies, call JobControl, and answer its views as JSON or its refusals as
// problem+json (400 naming the field, 404, 409; 503 when the twin has no job runner). Internal
// to services/api (it includes httplib.h through http_util.hpp).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "services/api/http_util.hpp"
#include "services/jobs/job_control.hpp"

namespace isac::api {

// Whether `path` is one of the job routes.
bool is_job_route(const std::string& path);

// Serves one request of a job route (`method` is GET for HEAD); `jobs` null answers 503.
// Throws sim::ConfigError for bad input (the server answers it as a 400 problem).
void serve_job_route(jobs::JobControl* jobs, const std::string& path, const std::string& method,
                     const httplib::Request& req, httplib::Response& res);

// Parses a POST /api/v1/training body (already JSON); throws sim::ConfigError naming the field.
jobs::TrainingRequest parse_training_request(const nlohmann::json& body);

// Parses a POST /api/v1/evaluations body (already JSON); throws sim::ConfigError naming the
// field (policy's path confinement is the runner's check).
jobs::EvaluationRequest parse_evaluation_request(const nlohmann::json& body);

}  // namespace isac::api
