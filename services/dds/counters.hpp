// Counters: the one listing of the twin's counters (msg::TwinCounters of idl/isac.idl): each
// field's name, how to reach it and what it counts. The JSON writer (services/dds/json.cpp)
// and every other listing (metrics, logs) iterate this table instead of naming the fields.
#pragma once

#include <array>
#include <cstdint>

#include "isac_idl/isac.h"

namespace isac::dds {

// One field of msg::TwinCounters.
struct TwinCounterField {
  // The IDL field name (also the JSON key).
  const char* name;
  // The field of a counters sample, writable.
  uint64_t& (*field)(isac::msg::TwinCounters& counters);
  // What it counts, one line.
  const char* help;
  // The field's value.
  uint64_t value(const isac::msg::TwinCounters& counters) const {
    return field(const_cast<isac::msg::TwinCounters&>(counters));
  }
};

// Every field of msg::TwinCounters, in IDL order.
extern const std::array<TwinCounterField, 21> kTwinCounterFields;

}  // namespace isac::dds
