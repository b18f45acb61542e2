#pragma once
// Move-only owners of SQLite handles: a connection, a prepared statement, an
// IMMEDIATE transaction. Internal to database/: this is the only header that
// includes sqlite3.h, and only database/*.cc include it.

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>

#include "database/knowledge_base.h"

namespace adaptune::database::sql {

/// Throws DatabaseError for a failed SQLite call, classified: a file that is
/// not a database, is corrupt, is read-only or cannot be opened is bad input; a
/// lock held past the timeout is kBusy.
[[noreturn]] void Throw(sqlite3* db,
                        int code,
                        const std::string& what,
                        const std::string& path);

class Connection {
 public:
  Connection() = default;
  /// `name`, when given, is what messages call the file (`path` may be a
  /// file: URI).
  Connection(const std::string& path,
             int flags,
             int busy_timeout_ms,
             const std::string& name = "");
  ~Connection();
  Connection(Connection&& other) noexcept;
  Connection& operator=(Connection&& other) noexcept;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* get() const { return db_; }
  const std::string& path() const { return path_; }
  /// Runs statements without results (schema, pragmas, BEGIN / COMMIT).
  void Exec(const std::string& sql, const char* what) const;
  [[noreturn]] void Fail(int code, const std::string& what) const {
    Throw(db_, code, what, path_);
  }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(const Connection& connection, const char* sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& operator=(Statement&&) = delete;

  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, int value) {
    return Bind(index, static_cast<int64_t>(value));
  }
  Statement& Bind(int index, double value);
  Statement& Bind(int index, const std::optional<double>& value);
  Statement& Bind(int index, const std::optional<int64_t>& value);
  Statement& Bind(int index, const std::string& value);
  Statement& BindNull(int index);
  /// Steps once: true while a row is available, false when done.
  bool Step();
  /// Steps to completion (for INSERT / UPDATE).
  void Run();
  void Reset();

  int64_t Int(int column) const;
  double Double(int column) const;
  std::optional<double> OptionalDouble(int column) const;
  std::optional<int64_t> OptionalInt(int column) const;
  std::string Text(int column) const;
  bool IsNull(int column) const;

 private:
  const Connection* connection_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

/// BEGIN IMMEDIATE on construction (waits up to the busy timeout for other
/// writers), ROLLBACK on destruction unless Commit() ran: nothing half-written
/// survives an exception.
class Transaction {
 public:
  explicit Transaction(const Connection& connection);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  const Connection* connection_;
  bool open_ = false;
};

}  // namespace adaptune::database::sql
