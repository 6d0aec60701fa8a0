#include "services/api/job_routes.hpp"

#include "services/sim/config.hpp"

namespace isac::api {

namespace {

using jobs::kEvaluationsPath;
using jobs::kTrainingPath;
// A job's and an evaluation's path up to the id ("/api/v1/training/").
const std::string kTrainingPrefix = std::string(kTrainingPath) + "/";
const std::string kEvaluationsPrefix = std::string(kEvaluationsPath) + "/";

// `value` as a string of `choices` (a list like "channel, none, perfect"), named `field`.
std::string text_field(const nlohmann::json& value, const std::string& field, const std::string& expected) {
  if (!value.is_string() || value.get<std::string>().empty()) {
    throw sim::ConfigError(field + " = " + value.dump().substr(0, 60) + ": expected " + expected);
  }
  return value.get<std::string>();
}

}  // namespace

bool is_job_route(const std::string& path) {
  return path == kTrainingPath || path.rfind(kTrainingPrefix, 0) == 0 || path == kEvaluationsPath ||
         path.rfind(kEvaluationsPrefix, 0) == 0;
}

jobs::TrainingRequest parse_training_request(const nlohmann::json& body) {
  only_keys(body, {"config", "epochs", "seed"});
  jobs::TrainingRequest r;
  if (body.contains("config")) {
    if (!body.at("config").is_object()) {
      throw sim::ConfigError("config = " + body.at("config").dump().substr(0, 60) +
                             ": expected a JSON object (overrides of the twin's scenario config)");
    }
    r.config_overrides = body.at("config");
  }
  if (!body.contains("epochs")) {
    throw sim::ConfigError("epochs: missing, expected an integer in [1, " + std::to_string(jobs::kMaxTrainingEpochs) +
                           "]");
  }
  r.epochs = unsigned_field(body.at("epochs"), "epochs", 1, jobs::kMaxTrainingEpochs);
  if (body.contains("seed")) r.seed = unsigned_field(body.at("seed"), "seed", 0, jobs::kMaxJobSeed);
  return r;
}

jobs::EvaluationRequest parse_evaluation_request(const nlohmann::json& body) {
  only_keys(body, {"policy", "episodes", "seed", "comm", "power"});
  const std::string policies =
      "one of random, greedy, lawnmower, lanes, cluster_hunter, or a checkpoint path in models/ or the data folder";
  jobs::EvaluationRequest r;
  if (!body.contains("policy")) throw sim::ConfigError("policy: missing, expected " + policies);
  r.policy = text_field(body.at("policy"), "policy", policies);
  if (body.contains("episodes")) {
    r.episodes = unsigned_field(body.at("episodes"), "episodes", 1, jobs::kMaxEvaluationEpisodes);
  }
  if (body.contains("seed")) r.seed = unsigned_field(body.at("seed"), "seed", 0, jobs::kMaxJobSeed);
  const std::string comms = "one of channel, none, perfect", powers = "one of learned, max";
  if (body.contains("comm")) r.comm = text_field(body.at("comm"), "comm", comms);
  if (r.comm != "channel" && r.comm != "none" && r.comm != "perfect") {
    throw sim::ConfigError("comm = \"" + r.comm.substr(0, 40) + "\": expected " + comms);
  }
  if (body.contains("power")) r.power = text_field(body.at("power"), "power", powers);
  if (r.power != "learned" && r.power != "max") {
    throw sim::ConfigError("power = \"" + r.power.substr(0, 40) + "\": expected " + powers);
  }
  return r;
}

void serve_job_route(jobs::JobControl* jobs, const std::string& path, const std::string& method,
                     const httplib::Request& req, httplib::Response& res) {
  if (!jobs) {
    return answer_problem(res, {503, "", "this twin runs no training or evaluation jobs", "", ""});
  }
  try {
    if (path == kTrainingPath) {
      if (method == "POST")
        return answer_json(res, to_json(jobs->create_training(parse_training_request(json_body(req)))), 202);
      nlohmann::json list = nlohmann::json::array();
      for (const jobs::TrainingView& v : jobs->list_training()) list.push_back(to_json(v, false));
      return answer_json(res, {{"jobs", list}});
    }
    if (path.rfind(kTrainingPrefix, 0) == 0) {
      const int64_t id = path_id(path, kTrainingPrefix, "id");
      if (method == "DELETE") return answer_json(res, to_json(jobs->cancel_training(id)));
      return answer_json(res, to_json(jobs->training(id)));
    }
    if (path == kEvaluationsPath) {
      return answer_json(res, to_json(jobs->create_evaluation(parse_evaluation_request(json_body(req)))), 202);
    }
    const int64_t id = path_id(path, kEvaluationsPrefix, "id");
    return answer_json(res, to_json(jobs->evaluation(id)));
  } catch (const jobs::JobNotFound& e) {
    answer_problem(res, {404, "", e.what(), "", ""});
  } catch (const jobs::JobConflict& e) {
    answer_problem(res, {409, "job state conflict", e.what(), "", ""});
  } catch (const jobs::JobQueueFull& e) {
    res.set_header("Retry-After", "60");
    answer_problem(res, {429, "job queue full", e.what(), "", ""});
  }
}

}  // namespace isac::api
