// Episode fields: the one listing of the fields of a stored episode (store::Episode with every
// field of sim::EpisodeResult): each field's name (the `episodes` column, the CSV header and the
// JSON key), how it is kept, and how to reach it. The store's columns, binds, reads and CSV
// (store.cpp) and the records' JSON (records.cpp) iterate this table instead of naming the
// fields. A new field is one line here plus a migration step in store.cpp that adds its column.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <variant>

#include "services/store/records.hpp"

namespace isac::store {

// How a field is kept in the database, the CSV and the JSON.
enum class FieldKind {
  // A uint64 (run id, seed): a TEXT column and CSV of decimal text, a JSON string (a JSON
  // number is read too); exact above 2^63.
  kU64Text,
  // An integer (int, long, int64_t): an INTEGER column, decimal in CSV, a JSON number.
  kInteger,
  // A double: a REAL column (bit-exact), shortest round-trip text in CSV, a JSON number.
  kReal,
  // A text: a TEXT column, as is in CSV (it must hold no comma or newline), a JSON string.
  kText,
};

// A field's value as its kind holds it: uint64_t (kU64Text), int64_t (kInteger), double
// (kReal), std::string (kText); the alternative's index is the kind's.
using FieldValue = std::variant<uint64_t, int64_t, double, std::string>;

// One field of a stored episode.
struct EpisodeField {
  // The column name, the CSV header and the JSON key.
  const char* name;
  // How it is kept.
  FieldKind kind;
  // Whether the store sets it when it writes the episode (finished_at: the time now),
  // ignoring the caller's value.
  bool set_by_store;
  // Whether a JSON object may lack it, which then reads as the kind's zero (0 or ""): fields
  // added after schema 1 and fields the store sets.
  bool optional_in_json;
  // The field's value in an episode.
  FieldValue (*get)(const Episode& episode);
  // Sets the field of an episode (`value` holds the kind's alternative; an integer is
  // converted to the field's own type).
  void (*set)(Episode& episode, const FieldValue& value);
};

// Every field of a stored episode, in CSV column order (also the JSON's fields).
extern const std::array<EpisodeField, 16> kEpisodeFields;

// The zero of a kind (what an optional field absent from JSON reads as).
FieldValue zero_value(FieldKind kind);

}  // namespace isac::store
