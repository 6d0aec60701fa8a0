// The episode field table (services/store/episode_fields.hpp): every field of kEpisodeFields,
// each set to its own value, comes back through the database (reopened), the CSV and the JSON;
// the episodes table's columns, the CSV header and the JSON keys are the table's names, so a
// field added to the table without its migration step (or the reverse) fails here.
#include "services/store/episode_fields.hpp"

#include <charconv>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "services/store/store.hpp"
#include "tests/store/store_test_dir.hpp"

namespace isac::store {
namespace {

using nlohmann::json;
using test::TestDir;

// An episode whose field i holds a value of its own, unlike every other field's and the
// defaults: uint64 above 2^63, integers beyond 32 bits where the field's type holds them,
// doubles that need 16 or 17 digits, texts naming the field.
Episode distinct_episode() {
  Episode e;
  for (size_t i = 0; i < kEpisodeFields.size(); ++i) {
    const EpisodeField& f = kEpisodeFields[i];
    const int64_t k = static_cast<int64_t>(i);
    switch (f.kind) {
      case FieldKind::kU64Text:
        f.set(e, (uint64_t{1} << 63) + 1000 * static_cast<uint64_t>(i) + 7);
        break;
      case FieldKind::kInteger: {
        const int64_t wide = (int64_t{1} << 40) + k;
        f.set(e, wide);
        if (std::get<int64_t>(f.get(e)) != wide) f.set(e, int64_t{-(1000003 + 1000 * k)});
        break;
      }
      case FieldKind::kReal:
        f.set(e, (i % 2 ? -1.0 : 1.0) * (1.0 / 3 + 0.1 * static_cast<double>(i)));
        break;
      case FieldKind::kText:
        f.set(e, std::string("text-") + f.name);
        break;
    }
  }
  return e;
}

// The fields of a CSV line, split at commas.
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}

// A CSV cell read back as field `f`'s value.
FieldValue parse_cell(const EpisodeField& f, const std::string& cell) {
  const char* end = cell.data() + cell.size();
  switch (f.kind) {
    case FieldKind::kU64Text:
      return u64_from_text(cell, f.name);
    case FieldKind::kInteger: {
      int64_t v = 0;
      auto [ptr, ec] = std::from_chars(cell.data(), end, v);
      EXPECT_TRUE(ec == std::errc() && ptr == end) << f.name << " = " << cell;
      return v;
    }
    case FieldKind::kReal: {
      double v = 0;
      auto [ptr, ec] = std::from_chars(cell.data(), end, v);
      EXPECT_TRUE(ec == std::errc() && ptr == end) << f.name << " = " << cell;
      return v;
    }
    case FieldKind::kText:
      break;
  }
  return cell;
}

// The SQL column type a kind is kept in.
std::string sql_type(FieldKind kind) {
  switch (kind) {
    case FieldKind::kInteger:
      return "INTEGER";
    case FieldKind::kReal:
      return "REAL";
    case FieldKind::kU64Text:
    case FieldKind::kText:
      break;
  }
  return "TEXT";
}

// The episodes table's columns in a store file: name -> declared type.
std::map<std::string, std::string> episode_columns(const std::filesystem::path& file) {
  std::map<std::string, std::string> columns;
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, "PRAGMA table_info(episodes)", -1, &s, nullptr), SQLITE_OK);
  while (sqlite3_step(s) == SQLITE_ROW) {
    columns[reinterpret_cast<const char*>(sqlite3_column_text(s, 1))] =
        reinterpret_cast<const char*>(sqlite3_column_text(s, 2));
  }
  sqlite3_finalize(s);
  sqlite3_close(db);
  return columns;
}

TEST(EpisodeFields, EveryFieldRoundTripsThroughTheStoreTheCsvAndTheJson) {
  TestDir dir;
  const Episode sent = distinct_episode();
  Episode added;
  {
    auto store = Store::open(dir.path());
    store->begin_run(sent.run_id, 1, "fields", json::object());
    added = store->add_episode(sent);
  }
  auto store = Store::open(dir.path());
  const EpisodePage page = store->list_episodes({sent.run_id, 0, 0});
  ASSERT_EQ(page.episodes.size(), 1u);
  const Episode& stored = page.episodes[0];

  std::istringstream csv(store->episodes_csv(sent.run_id));
  std::string header, line;
  std::getline(csv, header);
  std::getline(csv, line);
  const std::vector<std::string> cells = split_csv(line);
  ASSERT_EQ(cells.size(), kEpisodeFields.size()) << line;

  const Episode from_json = json::parse(json(stored).dump()).get<Episode>();
  for (size_t i = 0; i < kEpisodeFields.size(); ++i) {
    const EpisodeField& f = kEpisodeFields[i];
    SCOPED_TRACE(f.name);
    // What the store keeps: the caller's value, or (finished_at) the time it stamped.
    const FieldValue expected = f.set_by_store ? f.get(added) : f.get(sent);
    if (f.set_by_store) {
      EXPECT_NE(expected, f.get(sent));
      EXPECT_NE(expected, zero_value(f.kind));
    }
    EXPECT_EQ(expected.index(), static_cast<size_t>(f.kind));
    EXPECT_EQ(f.get(added), expected);
    EXPECT_EQ(f.get(stored), expected);
    EXPECT_EQ(parse_cell(f, cells[i]), expected) << cells[i];
    EXPECT_EQ(f.get(from_json), expected);
  }
  // No two fields share a value, so a column read into another field shows above.
  std::set<FieldValue> values;
  for (const EpisodeField& f : kEpisodeFields) values.insert(f.get(stored));
  EXPECT_EQ(values.size(), kEpisodeFields.size());
}

TEST(EpisodeFields, ColumnsCsvHeaderAndJsonKeysAreTheTablesNames) {
  TestDir dir;
  auto store = Store::open(dir.path());
  const Episode e = distinct_episode();
  store->begin_run(e.run_id, 1, "fields", json::object());
  store->add_episode(e);

  std::string names;
  std::set<std::string> unique;
  for (const EpisodeField& f : kEpisodeFields) {
    names += (names.empty() ? "" : ",") + std::string(f.name);
    unique.insert(f.name);
  }
  EXPECT_EQ(unique.size(), kEpisodeFields.size());
  std::istringstream csv(store->episodes_csv());
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, names);

  const json j = e;
  EXPECT_EQ(j.size(), kEpisodeFields.size());
  // Every migration together makes one column per field, of its kind's type.
  const std::map<std::string, std::string> columns = episode_columns(store->file());
  EXPECT_EQ(columns.size(), kEpisodeFields.size());
  for (const EpisodeField& f : kEpisodeFields) {
    SCOPED_TRACE(f.name);
    EXPECT_TRUE(j.contains(f.name));
    ASSERT_TRUE(columns.count(f.name));
    EXPECT_EQ(columns.at(f.name), sql_type(f.kind));
    // uint64 and text as JSON strings, integers and doubles as numbers of their type.
    const json& v = j.at(f.name);
    const bool is_string = f.kind == FieldKind::kU64Text || f.kind == FieldKind::kText;
    EXPECT_EQ(v.is_string(), is_string);
    EXPECT_EQ(v.is_number_integer(), f.kind == FieldKind::kInteger);
    EXPECT_EQ(v.is_number_float(), f.kind == FieldKind::kReal);
  }
}

TEST(EpisodeFields, JsonMayLackOnlyTheOptionalFields) {
  const json whole = distinct_episode();
  for (const EpisodeField& f : kEpisodeFields) {
    SCOPED_TRACE(f.name);
    json without = whole;
    without.erase(f.name);
    if (f.optional_in_json) {
      const Episode back = without.get<Episode>();
      EXPECT_EQ(f.get(back), zero_value(f.kind));
    } else {
      EXPECT_THROW(without.get<Episode>(), json::out_of_range);
    }
  }
}

}  // namespace
}  // namespace isac::store
