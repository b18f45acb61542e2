#include "database/sqlite.h"

#include <cstring>
#include <utility>

namespace adaptune::database::sql {

void Throw(sqlite3* db,
           int code,
           const std::string& what,
           const std::string& path) {
  const int primary = code & 0xff;
  std::string detail =
      db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(code);
  ErrorKind kind = ErrorKind::kFailure;
  std::string message = path + ": " + what + ": " + detail;
  switch (primary) {
    case SQLITE_NOTADB:
    case SQLITE_CORRUPT:
      kind = ErrorKind::kBadInput;
      message = path + ": not a usable adaptune database (" + detail + ")";
      break;
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
      kind = ErrorKind::kBadInput;
      break;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      kind = ErrorKind::kBusy;
      message = path + ": " + what +
                ": the database is locked by another writer (waited for the "
                "busy timeout)";
      break;
    case SQLITE_FULL:
      message = path + ": " + what + ": the disk is full (" + detail + ")";
      break;
    case SQLITE_IOERR:
      // The system's reason says more than "disk I/O error" (a file size
      // limit: "File too large").
      if (db != nullptr && sqlite3_system_errno(db) != 0)
        message +=
            " (" + std::string(std::strerror(sqlite3_system_errno(db))) + ")";
      break;
    default:
      break;
  }
  throw DatabaseError(kind, message);
}

SqliteConnection::SqliteConnection(const std::string& path,
                                   int flags,
                                   int busy_timeout_ms,
                                   const std::string& name)
    : Connection(name.empty() ? path : name) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string detail =
        db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw DatabaseError(
        ErrorKind::kBadInput,
        this->path() + ": cannot open the database (" + detail + ")");
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, busy_timeout_ms);
}

SqliteConnection::~SqliteConnection() {
  for (auto& [sql, stmt] : idle_) sqlite3_finalize(stmt);
  if (db_ != nullptr) sqlite3_close_v2(db_);
}

sqlite3_stmt* SqliteConnection::TakeIdle(const std::string& sql) const {
  std::lock_guard<std::mutex> lock(idle_mutex_);
  const auto it = idle_.find(sql);
  if (it == idle_.end()) return nullptr;
  sqlite3_stmt* stmt = it->second;
  idle_.erase(it);
  return stmt;
}

void SqliteConnection::GiveBack(const std::string& sql,
                                sqlite3_stmt* stmt) const {
  if (stmt == nullptr) return;
  sqlite3_reset(stmt);  // ends its read, if it was stepped: it holds nothing
  sqlite3_clear_bindings(stmt);
  std::lock_guard<std::mutex> lock(idle_mutex_);
  if (idle_.size() >= kKeptStatements) {
    sqlite3_finalize(stmt);
    return;
  }
  idle_.emplace(sql, stmt);
}

void SqliteConnection::Exec(const std::string& sql, const char* what) const {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
  if (error != nullptr) sqlite3_free(error);
  if (rc != SQLITE_OK) Fail(rc, what);
}

void SqliteConnection::Begin() const {
  Exec("BEGIN IMMEDIATE", "starting a write transaction");
}
void SqliteConnection::Commit() const { Exec("COMMIT", "committing"); }
void SqliteConnection::Rollback() const noexcept {
  sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

namespace {

class SqliteCursor final : public Cursor {
 public:
  SqliteCursor(const SqliteConnection& connection, const std::string& sql)
      : connection_(&connection), sql_(sql) {
    stmt_ = connection.TakeIdle(sql);
    if (stmt_ != nullptr) return;
    const int rc =
        sqlite3_prepare_v2(connection.get(), sql.c_str(), -1, &stmt_, nullptr);
    if (rc != SQLITE_OK) {
      sqlite3_finalize(stmt_);
      connection.Fail(rc, "preparing a statement");
    }
  }
  ~SqliteCursor() override { connection_->GiveBack(sql_, stmt_); }
  SqliteCursor(const SqliteCursor&) = delete;
  SqliteCursor& operator=(const SqliteCursor&) = delete;

  void Bind(int index, int64_t value) override {
    Check(sqlite3_bind_int64(stmt_, index, value));
  }
  void Bind(int index, double value) override {
    Check(sqlite3_bind_double(stmt_, index, value));
  }
  void Bind(int index, const std::string& value) override {
    Check(sqlite3_bind_text(stmt_, index, value.data(),
                            static_cast<int>(value.size()), SQLITE_TRANSIENT));
  }
  void BindNull(int index) override { Check(sqlite3_bind_null(stmt_, index)); }
  bool Step() override {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    connection_->Fail(rc, "running a statement");
  }
  int64_t Changes() const override {
    return sqlite3_changes(connection_->get());
  }
  void Reset() override {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  int64_t Int(int column) const override {
    return sqlite3_column_int64(stmt_, column);
  }
  double Double(int column) const override {
    return sqlite3_column_double(stmt_, column);
  }
  bool IsNull(int column) const override {
    return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
  }
  std::string Text(int column) const override {
    const auto* text = sqlite3_column_text(stmt_, column);
    const int size = sqlite3_column_bytes(stmt_, column);
    return text != nullptr ? std::string(reinterpret_cast<const char*>(text),
                                         static_cast<size_t>(size))
                           : "";
  }

 private:
  void Check(int rc) const {
    if (rc != SQLITE_OK) connection_->Fail(rc, "binding a value");
  }
  const SqliteConnection* connection_;
  std::string sql_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace

std::unique_ptr<Cursor> SqliteConnection::Prepare(
    const std::string& sql) const {
  return std::make_unique<SqliteCursor>(*this, sql);
}

}  // namespace adaptune::database::sql
