#pragma once
// The SQLite back end of the knowledge base (database/sql.h). Internal to
// database/: this is the only header that includes sqlite3.h, and only
// database/*.cc include it (and tests/knowledge_base_test.cc, which tests the
// statements it keeps).

#include <sqlite3.h>

#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "database/sql.h"

namespace adaptune::database::sql {

/// Throws DatabaseError for a failed SQLite call, classified: a file that is
/// not a database, is corrupt, is read-only or cannot be opened is bad input; a
/// lock held past the timeout is kBusy.
[[noreturn]] void Throw(sqlite3* db,
                        int code,
                        const std::string& what,
                        const std::string& path);

class SqliteConnection final : public Connection {
 public:
  /// `name`, when given, is what messages call the file (`path` may be a
  /// file: URI).
  SqliteConnection(const std::string& path,
                   int flags,
                   int busy_timeout_ms,
                   const std::string& name = "");
  ~SqliteConnection() override;
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  Dialect dialect() const override { return Dialect::kSqlite; }
  sqlite3* get() const { return db_; }
  void Exec(const std::string& sql, const char* what) const override;
  std::unique_ptr<Cursor> Prepare(const std::string& sql) const override;
  void Begin() const override;
  void Commit() const override;
  void Rollback() const noexcept override;
  [[noreturn]] void Fail(int code, const std::string& what) const {
    Throw(db_, code, what, path());
  }

  /// Statements are kept for their next use rather than finalized: a
  /// learning session journals every trial by the same INSERT, whose
  /// preparation (SQLite's parser) cost about as much as the rest of the
  /// write (BENCHMARKS.md). A statement prepared before from the same text
  /// and now idle (reset, its bindings cleared), or null.
  sqlite3_stmt* TakeIdle(const std::string& sql) const;
  /// Resets `stmt` and keeps it for the next Prepare of `sql`; finalizes it
  /// when kKeptStatements are kept already.
  void GiveBack(const std::string& sql, sqlite3_stmt* stmt) const;

 private:
  static constexpr size_t kKeptStatements = 64;
  sqlite3* db_ = nullptr;
  mutable std::mutex idle_mutex_;
  mutable std::unordered_multimap<std::string, sqlite3_stmt*> idle_;
};

}  // namespace adaptune::database::sql
