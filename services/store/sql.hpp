// The store's SQL helpers, shared by its source files (store.cpp: runs, episodes, scenario
// changes, policy activations; store_jobs.cpp: training jobs and evaluations): the failure
// message, statements, write transactions. Internal to services/store (it includes sqlite3.h).
#pragma once

#include <array>
#include <charconv>
#include <cstring>
#include <optional>
#include <string>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>
#include <sqlite3.h>

#include "services/sim/json_reader.hpp"
#include "services/store/store.hpp"

namespace isac::store::sql {

using nlohmann::json;

// The time now as stored: ISO-8601 UTC with milliseconds.
inline constexpr const char* kNowSql = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// What a failing call says: "FILE: OPERATION: SQLite's message".
inline std::string failure(const std::string& file, const std::string& op, const std::string& what) {
  return file + ": " + op + ": " + what;
}

// Throws the connection's last error as a StoreError.
[[noreturn]] inline void fail(sqlite3* db, const std::string& file, const std::string& op) {
  throw StoreError(failure(file, op, sqlite3_errmsg(db)));
}

// Runs SQL without results (one or more statements).
inline void exec(sqlite3* db, const std::string& file, const std::string& op, const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    std::string what = message ? message : sqlite3_errmsg(db);
    sqlite3_free(message);
    throw StoreError(failure(file, op, what));
  }
}

// One prepared statement: bind by 1-based index, step, read columns by 0-based index (or find
// one by name).
class Statement {
 public:
  Statement(sqlite3* db, const std::string& file, std::string op, const std::string& sql)
      : db_(db), file_(file), op_(std::move(op)) {
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK) fail(db_, file_, op_);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds an integer, a real, a text, a null or an optional of them.
  Statement& bind(int index, int64_t value) { return check(sqlite3_bind_int64(stmt_, index, value)); }
  Statement& bind(int index, double value) { return check(sqlite3_bind_double(stmt_, index, value)); }
  Statement& bind(int index, const std::string& value) {
    return check(sqlite3_bind_text(stmt_, index, value.data(), static_cast<int>(value.size()), SQLITE_TRANSIENT));
  }
  Statement& bind_null(int index) { return check(sqlite3_bind_null(stmt_, index)); }
  template <typename T>
  Statement& bind(int index, const std::optional<T>& value) {
    return value ? bind(index, *value) : bind_null(index);
  }

  // Steps once: true with a row to read, false when done.
  bool step() {
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(db_, file_, op_);
  }
  // Steps a statement without results to its end.
  void run() {
    while (step()) {
    }
  }

  // The index of the result column named `name` (its AS name); throws StoreError when the
  // statement has none.
  int column(const char* name) const {
    for (int col = 0, n = sqlite3_column_count(stmt_); col < n; ++col) {
      if (std::strcmp(sqlite3_column_name(stmt_, col), name) == 0) return col;
    }
    throw StoreError(failure(file_, op_, std::string("no result column ") + name));
  }

  // Reads a column of the current row.
  int64_t int64(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }
  bool is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string text(int col) const {
    const unsigned char* p = sqlite3_column_text(stmt_, col);
    return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(sqlite3_column_bytes(stmt_, col)))
             : std::string();
  }
  std::optional<std::string> optional_text(int col) const {
    return is_null(col) ? std::nullopt : std::optional<std::string>(text(col));
  }
  std::optional<int64_t> optional_int64(int col) const {
    return is_null(col) ? std::nullopt : std::optional<int64_t>(int64(col));
  }
  // A uint64 kept as decimal text.
  uint64_t u64(int col) const {
    try {
      return u64_from_text(text(col), sqlite3_column_name(stmt_, col));
    } catch (const std::invalid_argument& e) {
      throw StoreError(failure(file_, op_, e.what()));
    }
  }
  // A JSON document kept as text.
  json json_value(int col) const {
    try {
      return sim::parse_json_text(text(col), sqlite3_column_name(stmt_, col));
    } catch (const std::exception& e) {
      throw StoreError(failure(file_, op_, std::string(sqlite3_column_name(stmt_, col)) + ": " + e.what()));
    }
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail(db_, file_, op_);
    return *this;
  }

  sqlite3* db_;
  const std::string& file_;
  std::string op_;
  sqlite3_stmt* stmt_ = nullptr;
};

// A write transaction (BEGIN IMMEDIATE: takes the write lock at once, so a busy database waits
// in the busy timeout here and never fails half-way); rolled back unless committed.
class Transaction {
 public:
  Transaction(sqlite3* db, const std::string& file, std::string op) : db_(db), file_(file), op_(std::move(op)) {
    exec(db_, file_, op_, "BEGIN IMMEDIATE");
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  // Commits: the change is in the WAL (and, with synchronous=FULL, on disk) when this returns.
  void commit() {
    exec(db_, file_, op_, "COMMIT");
    done_ = true;
  }

 private:
  sqlite3* db_;
  const std::string& file_;
  std::string op_;
  bool done_ = false;
};

// A double in shortest round-trip form.
inline std::string double_text(double value) {
  std::array<char, 64> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), value);
  return ec == std::errc() ? std::string(buf.data(), end) : std::string("nan");
}

// SQL's LIMIT/OFFSET for a limit of 0 meaning all.
inline int64_t sql_limit(int64_t limit) { return limit > 0 ? limit : -1; }

}  // namespace isac::store::sql
