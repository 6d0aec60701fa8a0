#include "services/api/policy_routes.hpp"

#include <stdexcept>

#include "services/api/http_util.hpp"
#include "services/sim/config.hpp"

namespace isac::api {

void serve_checkpoints(PolicyControl& policy, httplib::Response& res) {
  nlohmann::json list = nlohmann::json::array();
  for (const CheckpointInfo& c : policy.checkpoints()) {
    list.push_back({{"id", c.id},
                    {"path", c.path},
                    {"bytes", c.bytes},
                    {"modified", c.modified},
                    {"sha256", c.sha256},
                    {"job_id", c.job_id ? nlohmann::json(*c.job_id) : nlohmann::json(nullptr)},
                    {"active", c.active}});
  }
  answer_json(res, {{"checkpoints", list}});
}

void serve_policy(PolicyControl& policy, const httplib::Request& req, httplib::Response& res) {
  const nlohmann::json body = json_body(req);
  only_keys(body, {"checkpoint"});
  const std::string allowed =
      "a checkpoint id of GET /api/v1/checkpoints, a training job id, or a path inside the models or data folder";
  if (!body.contains("checkpoint")) throw sim::ConfigError("checkpoint: missing, expected " + allowed);
  const nlohmann::json& value = body.at("checkpoint");
  std::string reference;
  if (value.is_string() && value.get<std::string>().find('\0') != std::string::npos) {
    throw sim::ConfigError("checkpoint = (a text with a NUL byte): expected " + allowed);
  } else if (value.is_string() && !value.get<std::string>().empty()) {
    reference = value.get<std::string>();
  } else if (value.is_number_integer() || value.is_number_unsigned()) {
    reference = "jobs/" + std::to_string(unsigned_field(value, "checkpoint", 1, 9223372036854775807ULL));
  } else {
    throw sim::ConfigError("checkpoint = " + value.dump().substr(0, 60) + ": expected " + allowed);
  }
  std::variant<PolicyActivation, Refusal> result;
  try {
    result = policy.activate(reference);
  } catch (const std::out_of_range& e) {
    return answer_problem(res, {404, "", e.what(), "checkpoint", ""});
  }
  if (const Refusal* refusal = std::get_if<Refusal>(&result)) {
    return answer_problem(res, {409, "policy refused", refusal->detail, "checkpoint", ""});
  }
  const PolicyActivation& a = std::get<PolicyActivation>(result);
  answer_json(res,
              {{"status", "accepted"},
               {"checkpoint", a.checkpoint},
               {"sha256", a.sha256},
               {"run_id", a.run_id},
               {"from_episode", a.from_episode},
               {"applies", "from episode " + std::to_string(a.from_episode) + ", once every agent has loaded it"}},
              202);
}

}  // namespace isac::api
