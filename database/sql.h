#pragma once
// The two back ends of the knowledge base behind one small interface: a
// connection that runs statements, a prepared statement with numbered
// parameters (?1, ?2, ... in the SQL text, as SQLite writes them) and a write
// transaction. Internal to database/: knowledge_base.cc writes its SQL once
// against this, sqlite.cc and postgres.cc implement it.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "database/knowledge_base.h"

namespace adaptune::database::sql {

enum class Dialect { kSqlite, kPostgres };

/// One prepared statement of a back end: parameters bound by number (from 1),
/// stepped row by row, columns read by number (from 0).
class Cursor {
 public:
  virtual ~Cursor() = default;
  virtual void Bind(int index, int64_t value) = 0;
  virtual void Bind(int index, double value) = 0;
  virtual void Bind(int index, const std::string& value) = 0;
  virtual void BindNull(int index) = 0;
  /// True while a row is available; false when done.
  virtual bool Step() = 0;
  /// Rows the statement inserted, changed or deleted (after it is done).
  virtual int64_t Changes() const = 0;
  /// Ready to bind and run again.
  virtual void Reset() = 0;
  virtual int64_t Int(int column) const = 0;
  virtual double Double(int column) const = 0;
  virtual std::string Text(int column) const = 0;
  virtual bool IsNull(int column) const = 0;
};

class Connection {
 public:
  virtual ~Connection() = default;
  virtual Dialect dialect() const = 0;
  /// What messages call the knowledge base: the file, or the PostgreSQL
  /// address without its password.
  const std::string& path() const { return path_; }
  /// Runs statements without results (schema, settings).
  virtual void Exec(const std::string& sql, const char* what) const = 0;
  virtual std::unique_ptr<Cursor> Prepare(const std::string& sql) const = 0;
  /// Starts a write transaction that has the knowledge base's writers take
  /// turns: SQLite's BEGIN IMMEDIATE; on PostgreSQL BEGIN and a transaction
  /// advisory lock every adaptune writer takes, so both back ends give the
  /// same one-writer-at-a-time semantics.
  virtual void Begin() const = 0;
  virtual void Commit() const = 0;
  /// Never throws: it runs in destructors.
  virtual void Rollback() const noexcept = 0;

 protected:
  explicit Connection(std::string path) : path_(std::move(path)) {}

 private:
  std::string path_;
};

class Statement {
 public:
  Statement(const Connection& connection, const std::string& sql)
      : cursor_(connection.Prepare(sql)) {}

  Statement& Bind(int index, int64_t value) {
    cursor_->Bind(index, value);
    return *this;
  }
  Statement& Bind(int index, int value) {
    return Bind(index, static_cast<int64_t>(value));
  }
  Statement& Bind(int index, double value) {
    cursor_->Bind(index, value);
    return *this;
  }
  Statement& Bind(int index, const std::string& value) {
    cursor_->Bind(index, value);
    return *this;
  }
  Statement& Bind(int index, const std::optional<double>& value) {
    return value ? Bind(index, *value) : BindNull(index);
  }
  Statement& Bind(int index, const std::optional<int64_t>& value) {
    return value ? Bind(index, *value) : BindNull(index);
  }
  Statement& BindNull(int index) {
    cursor_->BindNull(index);
    return *this;
  }
  bool Step() { return cursor_->Step(); }
  /// Steps to completion (INSERT / UPDATE / DELETE); returns the rows changed.
  int64_t Run() {
    while (Step()) {
    }
    return cursor_->Changes();
  }
  /// For INSERT ... RETURNING id: the new row's id, the statement done.
  int64_t InsertedId() {
    if (!Step())
      throw DatabaseError(ErrorKind::kFailure, "an insert returned no id");
    const int64_t id = Int(0);
    Run();
    return id;
  }
  void Reset() { cursor_->Reset(); }

  int64_t Int(int column) const { return cursor_->Int(column); }
  double Double(int column) const { return cursor_->Double(column); }
  std::string Text(int column) const { return cursor_->Text(column); }
  bool IsNull(int column) const { return cursor_->IsNull(column); }
  std::optional<double> OptionalDouble(int column) const {
    return IsNull(column) ? std::nullopt
                          : std::optional<double>(Double(column));
  }
  std::optional<int64_t> OptionalInt(int column) const {
    return IsNull(column) ? std::nullopt : std::optional<int64_t>(Int(column));
  }

 private:
  std::unique_ptr<Cursor> cursor_;
};

/// Begin() on construction, rolled back on destruction unless Commit() ran:
/// nothing half-written survives an exception.
class Transaction {
 public:
  explicit Transaction(const Connection& connection)
      : connection_(&connection) {
    connection.Begin();
    open_ = true;
  }
  ~Transaction() {
    if (open_) connection_->Rollback();
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit() {
    connection_->Commit();
    open_ = false;
  }

 private:
  const Connection* connection_;
  bool open_ = false;
};

}  // namespace adaptune::database::sql
