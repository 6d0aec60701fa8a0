#include "services/jobs/job_control.hpp"

namespace isac::jobs {

namespace {

// An optional JSON text as JSON (null when unset).
template <class T>
nlohmann::json optional_json(const std::optional<T>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

}  // namespace

std::string training_url(int64_t id) { return std::string(kTrainingPath) + "/" + std::to_string(id); }

std::string evaluation_url(int64_t id) { return std::string(kEvaluationsPath) + "/" + std::to_string(id); }

nlohmann::json to_json(const TrainingView& v, bool with_curve) {
  nlohmann::json j = {{"id", v.id},
                      {"url", training_url(v.id)},
                      {"state", v.state},
                      {"epoch", v.epoch},
                      {"epochs", v.epochs},
                      {"seed", v.seed},
                      {"eta_s", optional_json(v.eta_s)},
                      {"config", v.config_overrides},
                      {"checkpoint", optional_json(v.checkpoint)},
                      {"error", optional_json(v.error)},
                      {"created_at", v.created_at},
                      {"started_at", optional_json(v.started_at)},
                      {"ended_at", optional_json(v.ended_at)}};
  if (with_curve) {
    nlohmann::json curve = nlohmann::json::array();
    for (const CurvePoint& p : v.curve) {
      curve.push_back({{"epoch", p.epoch},
                       {"coverage", p.coverage},
                       {"discounted_reward", p.discounted_reward},
                       {"efficiency", p.efficiency}});
    }
    j["curve"] = curve;
  }
  return j;
}

nlohmann::json to_json(const EvaluationView& v) {
  return {{"id", v.id},
          {"url", evaluation_url(v.id)},
          {"state", v.state},
          {"policy", v.request.policy},
          {"episodes", v.request.episodes},
          {"seed", v.request.seed},
          {"comm", v.request.comm},
          {"power", v.request.power},
          {"result", optional_json(v.result)},
          {"error", optional_json(v.error)},
          {"created_at", v.created_at},
          {"started_at", optional_json(v.started_at)},
          {"ended_at", optional_json(v.ended_at)}};
}

}  // namespace isac::jobs
