// Store records: job state names, uint64 text and the JSON form of every record (an episode's
// from the table kEpisodeFields).
#include "services/store/records.hpp"

#include <charconv>
#include <stdexcept>

#include "services/store/episode_fields.hpp"

namespace isac::store {

namespace {

using nlohmann::json;

// A uint64 field of `j`: a decimal string or a non-negative integer number.
uint64_t u64_field(const json& j, const char* key) {
  const json& v = j.at(key);
  if (v.is_string()) return u64_from_text(v.get<std::string>(), key);
  if (v.is_number_unsigned()) return v.get<uint64_t>();
  if (v.is_number_integer() && v.get<int64_t>() >= 0) return static_cast<uint64_t>(v.get<int64_t>());
  throw std::invalid_argument(std::string(key) + " = " + v.dump() + ": expected a decimal integer in [0, 2^64)");
}

// An optional string field: null or absent is unset.
std::optional<std::string> optional_string(const json& j, const char* key) {
  if (!j.contains(key) || j.at(key).is_null()) return std::nullopt;
  return j.at(key).get<std::string>();
}

// An optional value as JSON (null when unset).
template <typename T>
json optional_json(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

}  // namespace

std::string job_state_name(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kFinished:
      return "finished";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

JobState job_state_from_name(const std::string& name) {
  for (JobState s :
       {JobState::kQueued, JobState::kRunning, JobState::kFinished, JobState::kFailed, JobState::kCancelled}) {
    if (job_state_name(s) == name) return s;
  }
  throw std::invalid_argument("job state = " + name + ": expected queued, running, finished, failed or cancelled");
}

bool job_state_is_terminal(JobState state) {
  return state == JobState::kFinished || state == JobState::kFailed || state == JobState::kCancelled;
}

std::string u64_text(uint64_t value) { return std::to_string(value); }

uint64_t u64_from_text(const std::string& text, const std::string& name) {
  uint64_t value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    throw std::invalid_argument(name + " = " + text + ": expected a decimal integer in [0, 2^64)");
  }
  return value;
}

void to_json(json& j, const Run& r) {
  j = json{{"id", u64_text(r.id)},   {"seed", u64_text(r.seed)},   {"label", r.label},
           {"config", r.config},     {"started_at", r.started_at}, {"ended_at", optional_json(r.ended_at)},
           {"episodes", r.episodes}, {"aborted", r.aborted}};
}

void from_json(const json& j, Run& r) {
  r.id = u64_field(j, "id");
  r.seed = u64_field(j, "seed");
  r.label = j.value("label", std::string());
  r.config = j.value("config", json::object());
  r.started_at = j.value("started_at", std::string());
  r.ended_at = optional_string(j, "ended_at");
  r.episodes = j.value("episodes", int64_t{0});
  r.aborted = j.value("aborted", false);
}

void to_json(json& j, const Episode& e) {
  j = json::object();
  for (const EpisodeField& f : kEpisodeFields) {
    const FieldValue v = f.get(e);
    switch (f.kind) {
      case FieldKind::kU64Text:
        j[f.name] = u64_text(std::get<uint64_t>(v));
        break;
      case FieldKind::kInteger:
        j[f.name] = std::get<int64_t>(v);
        break;
      case FieldKind::kReal:
        j[f.name] = std::get<double>(v);
        break;
      case FieldKind::kText:
        j[f.name] = std::get<std::string>(v);
        break;
    }
  }
}

void from_json(const json& j, Episode& e) {
  for (const EpisodeField& f : kEpisodeFields) {
    if (f.optional_in_json && !j.contains(f.name)) {
      f.set(e, zero_value(f.kind));
      continue;
    }
    switch (f.kind) {
      case FieldKind::kU64Text:
        f.set(e, u64_field(j, f.name));
        break;
      case FieldKind::kInteger:
        f.set(e, j.at(f.name).get<int64_t>());
        break;
      case FieldKind::kReal:
        f.set(e, j.at(f.name).get<double>());
        break;
      case FieldKind::kText:
        f.set(e, j.at(f.name).get<std::string>());
        break;
    }
  }
}

void to_json(json& j, const TrainingJob& t) {
  j = json{{"id", t.id},
           {"state", job_state_name(t.state)},
           {"config_overrides", t.config_overrides},
           {"epochs", t.epochs},
           {"seed", u64_text(t.seed)},
           {"out_dir", t.out_dir},
           {"pid", optional_json(t.pid)},
           {"created_at", t.created_at},
           {"started_at", optional_json(t.started_at)},
           {"ended_at", optional_json(t.ended_at)},
           {"error", optional_json(t.error)},
           {"checkpoint", optional_json(t.checkpoint)}};
}

void from_json(const json& j, TrainingJob& t) {
  t.id = j.at("id").get<int64_t>();
  t.state = job_state_from_name(j.at("state").get<std::string>());
  t.config_overrides = j.value("config_overrides", json::object());
  t.epochs = j.at("epochs").get<int64_t>();
  t.seed = u64_field(j, "seed");
  t.out_dir = j.value("out_dir", std::string());
  t.pid =
      j.contains("pid") && !j.at("pid").is_null() ? std::optional<int64_t>(j.at("pid").get<int64_t>()) : std::nullopt;
  t.created_at = j.value("created_at", std::string());
  t.started_at = optional_string(j, "started_at");
  t.ended_at = optional_string(j, "ended_at");
  t.error = optional_string(j, "error");
  t.checkpoint = optional_string(j, "checkpoint");
}

void to_json(json& j, const TrainingCurvePoint& p) {
  j = json{{"job_id", p.job_id},         {"epoch", p.epoch},
           {"coverage", p.coverage},     {"discounted_reward", p.discounted_reward},
           {"efficiency", p.efficiency}, {"stats", p.stats}};
}

void from_json(const json& j, TrainingCurvePoint& p) {
  p.job_id = j.at("job_id").get<int64_t>();
  p.epoch = j.at("epoch").get<int64_t>();
  p.coverage = j.at("coverage").get<double>();
  p.discounted_reward = j.at("discounted_reward").get<double>();
  p.efficiency = j.at("efficiency").get<double>();
  p.stats = j.value("stats", json::object());
}

void to_json(json& j, const Evaluation& e) {
  j = json{{"id", e.id},
           {"state", job_state_name(e.state)},
           {"request", e.request},
           {"config", e.config},
           {"pid", optional_json(e.pid)},
           {"created_at", e.created_at},
           {"started_at", optional_json(e.started_at)},
           {"ended_at", optional_json(e.ended_at)},
           {"error", optional_json(e.error)},
           {"result", e.result ? *e.result : json(nullptr)}};
}

void from_json(const json& j, Evaluation& e) {
  e.id = j.at("id").get<int64_t>();
  e.state = job_state_from_name(j.at("state").get<std::string>());
  e.request = j.value("request", json::object());
  e.config = j.value("config", json::object());
  e.pid =
      j.contains("pid") && !j.at("pid").is_null() ? std::optional<int64_t>(j.at("pid").get<int64_t>()) : std::nullopt;
  e.created_at = j.value("created_at", std::string());
  e.started_at = optional_string(j, "started_at");
  e.ended_at = optional_string(j, "ended_at");
  e.error = optional_string(j, "error");
  e.result = j.contains("result") && !j.at("result").is_null() ? std::optional<json>(j.at("result")) : std::nullopt;
}

void to_json(json& j, const ScenarioChange& c) {
  j = json{{"id", c.id}, {"at", c.at}, {"config", c.config}, {"source", c.source}};
}

void from_json(const json& j, ScenarioChange& c) {
  c.id = j.at("id").get<int64_t>();
  c.at = j.value("at", std::string());
  c.config = j.at("config");
  c.source = j.value("source", std::string());
}

}  // namespace isac::store
