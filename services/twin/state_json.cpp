#include "services/twin/state_json.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "services/dds/counters.hpp"

namespace isac::twin {

namespace {

// Appends JSON text; every number as nlohmann::json::dump() writes it.
class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}

  // `"key":` (a key needs no escaping: the IDL's field names).
  Writer& key(std::string_view k) {
    out_ += '"';
    out_ += k;
    out_ += "\":";
    return *this;
  }
  // A double: null when not finite, else nlohmann's shortest round-trip form.
  Writer& number(double v) {
    if (!std::isfinite(v)) {
      out_ += "null";
      return *this;
    }
    std::array<char, 64> buffer;
    // nlohmann's own double formatting (what dump() calls), so the text is the same.
    const char* end = nlohmann::detail::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
    out_.append(buffer.data(), static_cast<size_t>(end - buffer.data()));
    return *this;
  }
  // An integer of any width.
  template <class Int>
  Writer& integer(Int v) {
    std::array<char, 24> buffer;
    const auto end = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v).ptr;
    out_.append(buffer.data(), static_cast<size_t>(end - buffer.data()));
    return *this;
  }
  Writer& boolean(bool v) {
    out_ += v ? "true" : "false";
    return *this;
  }
  Writer& raw(char c) {
    out_ += c;
    return *this;
  }

 private:
  std::string& out_;
};

void write_vec3(Writer& w, const isac::msg::Vec3& v) {
  w.raw('{').key("x_m").number(v.x_m()).raw(',').key("y_m").number(v.y_m()).raw(',').key("z_m").number(v.z_m()).raw(
      '}');
}

// Writes `items` as an array, each by `one`.
template <class Seq, class One>
void write_array(Writer& w, const Seq& items, One one) {
  w.raw('[');
  bool first = true;
  for (const auto& item : items) {
    if (!first) w.raw(',');
    first = false;
    one(item);
  }
  w.raw(']');
}

// The counters' fields sorted by name (the order of a JSON object's keys).
const std::vector<const isac::dds::TwinCounterField*>& sorted_counter_fields() {
  static const std::vector<const isac::dds::TwinCounterField*> sorted = [] {
    std::vector<const isac::dds::TwinCounterField*> fields;
    for (const auto& f : isac::dds::kTwinCounterFields) fields.push_back(&f);
    std::sort(fields.begin(), fields.end(),
              [](const auto* a, const auto* b) { return std::string_view(a->name) < std::string_view(b->name); });
    return fields;
  }();
  return sorted;
}

}  // namespace

std::string state_json_text(const isac::msg::ScenarioState& s) {
  std::string out;
  out.reserve(256 + 130 * s.targets().size() +
              (220 + 60 * (s.uavs().empty() ? 0 : s.uavs()[0].sensed().size())) * s.uavs().size() +
              70 * s.links().size() + 60 * s.base_stations().size());
  Writer w(out);
  // Keys in sorted order, as nlohmann's objects (std::map) keep them.
  w.raw('{').key("base_stations");
  write_array(w, s.base_stations(), [&](const isac::msg::BaseStationState& b) {
    w.raw('{').key("id").integer(b.id()).raw(',').key("position");
    write_vec3(w, b.position());
    w.raw('}');
  });
  w.raw(',').key("counters").raw('{');
  bool first = true;
  for (const auto* f : sorted_counter_fields()) {
    if (!first) w.raw(',');
    first = false;
    w.key(f->name).integer(f->value(s.counters()));
  }
  w.raw('}');
  w.raw(',').key("done").boolean(s.done());
  w.raw(',').key("episode").integer(s.episode());
  w.raw(',').key("links");
  write_array(w, s.links(), [&](const isac::msg::RadioLink& l) {
    w.raw('{').key("rx").integer(l.rx()).raw(',').key("sinr_db").number(l.sinr_db());
    w.raw(',').key("status").integer(l.status()).raw(',').key("tx").integer(l.tx()).raw('}');
  });
  const auto& m = s.metrics();
  w.raw(',').key("metrics").raw('{');
  w.key("decoded").integer(m.decoded()).raw(',').key("detected").integer(m.detected());
  w.raw(',').key("episode_coverage").number(m.episode_coverage());
  w.raw(',').key("instant_coverage").number(m.instant_coverage());
  w.raw(',').key("lost").integer(m.lost());
  w.raw(',').key("missed_actions").integer(m.missed_actions());
  w.raw(',').key("missing_messages").integer(m.missing_messages());
  w.raw(',').key("reward").number(m.reward());
  w.raw(',').key("reward_db_sum").number(m.reward_db_sum());
  w.raw(',').key("sensed_links").integer(m.sensed_links());
  w.raw(',').key("step_latency_ms").number(m.step_latency_ms());
  w.raw(',').key("transmitted").integer(m.transmitted()).raw('}');
  w.raw(',').key("run_id").integer(s.run_id());
  w.raw(',').key("step").integer(s.step());
  w.raw(',').key("targets");
  write_array(w, s.targets(), [&](const isac::msg::TargetState& t) {
    w.raw('{').key("covered").boolean(t.covered()).raw(',').key("id").integer(t.id()).raw(',').key("position");
    write_vec3(w, t.position());
    w.raw(',').key("rcs_dbsm").number(t.rcs_dbsm()).raw(',').key("rcs_model").integer(t.rcs_model());
    w.raw(',').key("sensed_now").boolean(t.sensed_now()).raw('}');
  });
  w.raw(',').key("time_s").number(s.time_s());
  w.raw(',').key("uavs");
  write_array(w, s.uavs(), [&](const isac::msg::UavState& u) {
    w.raw('{').key("agent_answered").boolean(u.agent_answered()).raw(',').key("id").integer(u.id());
    w.raw(',').key("move").integer(u.move()).raw(',').key("position");
    write_vec3(w, u.position());
    w.raw(',').key("power_index").integer(u.power_index());
    w.raw(',').key("sensed");
    write_array(w, u.sensed(), [&](const isac::msg::SensedLink& l) {
      w.raw('{').key("bs").integer(l.bs()).raw(',').key("snr_db").number(l.snr_db());
      w.raw(',').key("target").integer(l.target()).raw('}');
    });
    w.raw(',').key("sensed_count").integer(u.sensed_count());
    w.raw(',').key("transmitting").boolean(u.transmitting());
    w.raw(',').key("tx_power_dbm").number(u.tx_power_dbm()).raw('}');
  });
  w.raw('}');
  return out;
}

}  // namespace isac::twin
