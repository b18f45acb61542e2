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
        message += " (" + std::string(std::strerror(sqlite3_system_errno(db))) +
                   ")";
      break;
    default:
      break;
  }
  throw DatabaseError(kind, message);
}

Connection::Connection(const std::string& path,
                       int flags,
                       int busy_timeout_ms,
                       const std::string& name)
    : path_(name.empty() ? path : name) {
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string detail =
        db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw DatabaseError(ErrorKind::kBadInput,
                        path_ + ": cannot open the database (" + detail + ")");
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, busy_timeout_ms);
}

Connection::~Connection() {
  if (db_ != nullptr) sqlite3_close_v2(db_);
}

Connection::Connection(Connection&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)), path_(std::move(other.path_)) {}

Connection& Connection::operator=(Connection&& other) noexcept {
  if (this != &other) {
    if (db_ != nullptr) sqlite3_close_v2(db_);
    db_ = std::exchange(other.db_, nullptr);
    path_ = std::move(other.path_);
  }
  return *this;
}

void Connection::Exec(const std::string& sql, const char* what) const {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error);
  if (error != nullptr) sqlite3_free(error);
  if (rc != SQLITE_OK) Fail(rc, what);
}

Statement::Statement(const Connection& connection, const char* sql)
    : connection_(&connection), sql_(sql) {
  const int rc = sqlite3_prepare_v2(connection.get(), sql, -1, &stmt_, nullptr);
  if (rc != SQLITE_OK) connection.Fail(rc, "preparing a statement");
}

Statement::~Statement() {
  if (stmt_ != nullptr) sqlite3_finalize(stmt_);
}

Statement::Statement(Statement&& other) noexcept
    : connection_(other.connection_),
      stmt_(std::exchange(other.stmt_, nullptr)),
      sql_(std::move(other.sql_)) {}

namespace {
void CheckBind(const Connection& c, int rc) {
  if (rc != SQLITE_OK) c.Fail(rc, "binding a value");
}
}  // namespace

Statement& Statement::Bind(int index, int64_t value) {
  CheckBind(*connection_, sqlite3_bind_int64(stmt_, index, value));
  return *this;
}
Statement& Statement::Bind(int index, double value) {
  CheckBind(*connection_, sqlite3_bind_double(stmt_, index, value));
  return *this;
}
Statement& Statement::Bind(int index, const std::optional<double>& value) {
  return value ? Bind(index, *value) : BindNull(index);
}
Statement& Statement::Bind(int index, const std::optional<int64_t>& value) {
  return value ? Bind(index, *value) : BindNull(index);
}
Statement& Statement::Bind(int index, const std::string& value) {
  CheckBind(*connection_, sqlite3_bind_text(stmt_, index, value.data(),
                                            static_cast<int>(value.size()),
                                            SQLITE_TRANSIENT));
  return *this;
}
Statement& Statement::BindNull(int index) {
  CheckBind(*connection_, sqlite3_bind_null(stmt_, index));
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  connection_->Fail(rc, "running a statement");
}

void Statement::Run() {
  while (Step()) {
  }
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int64_t Statement::Int(int column) const {
  return sqlite3_column_int64(stmt_, column);
}
double Statement::Double(int column) const {
  return sqlite3_column_double(stmt_, column);
}
bool Statement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}
std::optional<double> Statement::OptionalDouble(int column) const {
  return IsNull(column) ? std::nullopt : std::optional<double>(Double(column));
}
std::optional<int64_t> Statement::OptionalInt(int column) const {
  return IsNull(column) ? std::nullopt : std::optional<int64_t>(Int(column));
}
std::string Statement::Text(int column) const {
  const auto* text = sqlite3_column_text(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  return text != nullptr ? std::string(reinterpret_cast<const char*>(text),
                                       static_cast<size_t>(size))
                         : "";
}

Transaction::Transaction(const Connection& connection)
    : connection_(&connection) {
  connection.Exec("BEGIN IMMEDIATE", "starting a write transaction");
  open_ = true;
}

Transaction::~Transaction() {
  if (open_)
    sqlite3_exec(connection_->get(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::Commit() {
  connection_->Exec("COMMIT", "committing");
  open_ = false;
}

}  // namespace adaptune::database::sql
