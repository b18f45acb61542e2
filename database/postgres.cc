#include "database/postgres.h"

#include <dlfcn.h>
#include <libpq-fe.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <type_traits>
#include <vector>

namespace adaptune::database::sql {
namespace {

// libpq, loaded when a PostgreSQL address is first opened: a program that
// only ever uses SQLite files does not pay for loading it and the libraries it
// needs (TLS, Kerberos, LDAP: about 10 ms of every start on the dev machine,
// which every process started per experiment would pay).
struct Libpq {
  decltype(&::PQclear) clear;
  decltype(&::PQcmdTuples) cmdTuples;
  decltype(&::PQconnectdbParams) connectdbParams;
  decltype(&::PQconninfoFree) conninfoFree;
  decltype(&::PQconninfoParse) conninfoParse;
  decltype(&::PQerrorMessage) errorMessage;
  decltype(&::PQexec) exec;
  decltype(&::PQexecParams) execParams;
  decltype(&::PQfinish) finish;
  decltype(&::PQfreemem) freemem;
  decltype(&::PQgetisnull) getisnull;
  decltype(&::PQgetlength) getlength;
  decltype(&::PQgetvalue) getvalue;
  decltype(&::PQntuples) ntuples;
  decltype(&::PQresultErrorField) resultErrorField;
  decltype(&::PQresultErrorMessage) resultErrorMessage;
  decltype(&::PQresultStatus) resultStatus;
  decltype(&::PQsetNoticeProcessor) setNoticeProcessor;
  decltype(&::PQstatus) status;
};

const Libpq& Pq() {
  static const Libpq lib = [] {
    void* handle = dlopen("libpq.so.5", RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = dlerror();
      throw DatabaseError(
          ErrorKind::kFailure,
          std::string("PostgreSQL's client library cannot be loaded (Debian "
                      "package libpq5): ") +
              (why != nullptr ? why : "libpq.so.5 not found"));
    }
    Libpq lib{};
    auto Load = [handle](auto* slot, const char* name) {
      void* symbol = dlsym(handle, name);
      if (symbol == nullptr)
        throw DatabaseError(ErrorKind::kFailure,
                            std::string("libpq.so.5 lacks ") + name);
      *slot = reinterpret_cast<std::remove_pointer_t<decltype(slot)>>(symbol);
    };
    Load(&lib.clear, "PQclear");
    Load(&lib.cmdTuples, "PQcmdTuples");
    Load(&lib.connectdbParams, "PQconnectdbParams");
    Load(&lib.conninfoFree, "PQconninfoFree");
    Load(&lib.conninfoParse, "PQconninfoParse");
    Load(&lib.errorMessage, "PQerrorMessage");
    Load(&lib.exec, "PQexec");
    Load(&lib.execParams, "PQexecParams");
    Load(&lib.finish, "PQfinish");
    Load(&lib.freemem, "PQfreemem");
    Load(&lib.getisnull, "PQgetisnull");
    Load(&lib.getlength, "PQgetlength");
    Load(&lib.getvalue, "PQgetvalue");
    Load(&lib.ntuples, "PQntuples");
    Load(&lib.resultErrorField, "PQresultErrorField");
    Load(&lib.resultErrorMessage, "PQresultErrorMessage");
    Load(&lib.resultStatus, "PQresultStatus");
    Load(&lib.setNoticeProcessor, "PQsetNoticeProcessor");
    Load(&lib.status, "PQstatus");
    return lib;
  }();
  return lib;
}

// libpq's message on one line: its line breaks and indents as single spaces.
std::string Trim(const char* text) {
  std::string s;
  for (const char* c = text != nullptr ? text : ""; *c != '\0'; ++c) {
    const bool space = *c == '\n' || *c == '\t' || *c == ' ';
    if (!space) {
      s += *c;
    } else if (!s.empty() && s.back() != ' ') {
      s += ' ';
    }
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

class PostgresConnection final : public Connection {
 public:
  PostgresConnection(PGconn* conn, std::string name)
      : Connection(std::move(name)), conn_(conn) {}
  ~PostgresConnection() override { Pq().finish(conn_); }
  PostgresConnection(const PostgresConnection&) = delete;
  PostgresConnection& operator=(const PostgresConnection&) = delete;

  Dialect dialect() const override { return Dialect::kPostgres; }
  PGconn* get() const { return conn_; }

  void Exec(const std::string& sql, const char* what) const override {
    PGresult* r = Pq().exec(conn_, sql.c_str());
    Check(r, what);
    Pq().clear(r);
  }
  std::unique_ptr<Cursor> Prepare(const std::string& sql) const override;
  void Begin() const override {
    // One writer at a time, as SQLite's BEGIN IMMEDIATE: a transaction
    // advisory lock on this knowledge base (its schema's oid), released by
    // COMMIT or ROLLBACK.
    Exec(
        "BEGIN; SELECT pg_advisory_xact_lock(n.oid::bigint) FROM pg_namespace "
        "n WHERE n.nspname = current_schema()",
        "starting a write transaction");
  }
  void Commit() const override { Exec("COMMIT", "committing"); }
  void Rollback() const noexcept override {
    PGresult* r = Pq().exec(conn_, "ROLLBACK");
    Pq().clear(r);
  }

  /// Throws for a failed result (and clears it), classified by SQLSTATE.
  void Check(PGresult* r, const char* what) const {
    const ExecStatusType status = Pq().resultStatus(r);
    if (r != nullptr &&
        (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK))
      return;
    const char* state =
        r != nullptr ? Pq().resultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
    const std::string code = state != nullptr ? state : "";
    std::string detail = Trim(r != nullptr ? Pq().resultErrorMessage(r) : "");
    if (detail.empty()) detail = Trim(Pq().errorMessage(conn_));
    Pq().clear(r);
    ErrorKind kind = ErrorKind::kFailure;
    std::string message = path() + ": " + what + ": " + detail;
    if (Pq().status(conn_) == CONNECTION_BAD || code.rfind("08", 0) == 0 ||
        code == "57P01") {
      message = path() + ": " + what +
                ": the connection to the server was lost (" + detail + ")";
    } else if (code == "55P03" || code == "40P01" || code == "40001") {
      kind = ErrorKind::kBusy;
      message = path() + ": " + what +
                ": the knowledge base is locked by another writer (waited "
                "for the lock timeout)";
    } else if (code == "25006" || code == "42501") {
      kind = ErrorKind::kBadInput;  // read-only transaction; permission denied
    } else if (code == "53100") {
      message =
          path() + ": " + what + ": the server's disk is full (" + detail + ")";
    }
    throw DatabaseError(kind, message);
  }

 private:
  PGconn* conn_;
};

// A statement's text with SQLite's ?N parameters written as PostgreSQL's $N
// (knowledge_base.cc's SQL has no '?' inside its string literals).
std::string Placeholders(const std::string& sql) {
  std::string out;
  out.reserve(sql.size());
  for (size_t i = 0; i < sql.size(); ++i) {
    if (sql[i] == '?' && i + 1 < sql.size() &&
        std::isdigit(static_cast<unsigned char>(sql[i + 1]))) {
      out += '$';
    } else {
      out += sql[i];
    }
  }
  return out;
}

// Runs when first stepped, with every parameter sent as text (the server
// types each from its place in the statement); rows are then read from the
// result. Numbers travel as %.17g text, which reads back to the same double.
class PostgresCursor final : public Cursor {
 public:
  PostgresCursor(const PostgresConnection& connection, std::string sql)
      : connection_(&connection), sql_(Placeholders(sql)) {}
  ~PostgresCursor() override { Pq().clear(result_); }
  PostgresCursor(const PostgresCursor&) = delete;
  PostgresCursor& operator=(const PostgresCursor&) = delete;

  void Bind(int index, int64_t value) override {
    Set(index, std::to_string(value));
  }
  void Bind(int index, double value) override {
    char text[32];
    std::snprintf(text, sizeof(text), "%.17g", value);
    Set(index, text);
  }
  void Bind(int index, const std::string& value) override { Set(index, value); }
  void BindNull(int index) override { Set(index, std::nullopt); }

  bool Step() override {
    if (result_ == nullptr) {
      std::vector<const char*> values;
      values.reserve(params_.size());
      for (const auto& p : params_) values.push_back(p ? p->c_str() : nullptr);
      result_ = Pq().execParams(connection_->get(), sql_.c_str(),
                                static_cast<int>(values.size()), nullptr,
                                values.data(), nullptr, nullptr, 0);
      try {
        connection_->Check(result_, "running a statement");
      } catch (...) {
        result_ = nullptr;  // Check cleared it
        throw;
      }
      row_ = -1;
    }
    return ++row_ < Pq().ntuples(result_);
  }
  int64_t Changes() const override {
    return result_ != nullptr ? std::atoll(Pq().cmdTuples(result_)) : 0;
  }
  void Reset() override {
    Pq().clear(result_);
    result_ = nullptr;
    params_.clear();
  }
  int64_t Int(int column) const override {
    return std::strtoll(Value(column), nullptr, 10);
  }
  double Double(int column) const override {
    return std::strtod(Value(column), nullptr);
  }
  std::string Text(int column) const override {
    return std::string(Value(column), static_cast<size_t>(Pq().getlength(
                                          result_, row_, column)));
  }
  bool IsNull(int column) const override {
    return Pq().getisnull(result_, row_, column) != 0;
  }

 private:
  void Set(int index, std::optional<std::string> value) {
    if (index > static_cast<int>(params_.size()))
      params_.resize(static_cast<size_t>(index));
    params_[static_cast<size_t>(index - 1)] = std::move(value);
  }
  const char* Value(int column) const {
    return Pq().getvalue(result_, row_, column);
  }

  const PostgresConnection* connection_;
  std::string sql_;
  std::vector<std::optional<std::string>> params_;
  PGresult* result_ = nullptr;
  int row_ = -1;
};

std::unique_ptr<Cursor> PostgresConnection::Prepare(
    const std::string& sql) const {
  return std::make_unique<PostgresCursor>(*this, sql);
}

void IgnoreNotice(void*, const char*) {}

}  // namespace

std::string PostgresDisplayName(const std::string& address) {
  char* error = nullptr;
  PQconninfoOption* options = Pq().conninfoParse(address.c_str(), &error);
  if (options == nullptr) {
    Pq().freemem(error);
    return "";
  }
  std::string user, host, port, db;
  for (PQconninfoOption* o = options; o->keyword != nullptr; ++o) {
    if (o->val == nullptr) continue;
    const std::string k = o->keyword;
    if (k == "user") user = o->val;
    if (k == "host" || (k == "hostaddr" && host.empty())) host = o->val;
    if (k == "port") port = o->val;
    if (k == "dbname") db = o->val;
  }
  Pq().conninfoFree(options);
  std::string name = "postgresql://";
  if (!user.empty()) name += user + "@";
  name += host;
  if (!port.empty()) name += ":" + port;
  return name + "/" + db;
}

std::unique_ptr<Connection> ConnectPostgres(const std::string& address,
                                            int lock_timeout_ms) {
  char* error = nullptr;
  PQconninfoOption* parsed = Pq().conninfoParse(address.c_str(), &error);
  if (parsed == nullptr) {
    const std::string why =
        error != nullptr ? Trim(error) : "libpq cannot parse it";
    Pq().freemem(error);
    throw DatabaseError(ErrorKind::kBadInput,
                        "--db " + address +
                            ": not a valid PostgreSQL connection string (" +
                            why + ")");
  }
  Pq().conninfoFree(parsed);
  const std::string name = PostgresDisplayName(address);
  // Defaults first, the user's address last: what it says wins.
  const char* keys[] = {"connect_timeout", "application_name", "dbname",
                        nullptr};
  const char* values[] = {"10", "adaptune", address.c_str(), nullptr};
  PGconn* conn = Pq().connectdbParams(keys, values, 1);
  if (conn == nullptr)
    throw DatabaseError(ErrorKind::kFailure,
                        name + ": cannot connect (out of memory)");
  if (Pq().status(conn) != CONNECTION_OK) {
    const std::string why = Trim(Pq().errorMessage(conn));
    Pq().finish(conn);
    // libpq checks an option's value (a port that is not a number, an
    // unknown sslmode) only here: the address itself is wrong.
    if (why.rfind("invalid ", 0) == 0)
      throw DatabaseError(ErrorKind::kBadInput,
                          "--db " + name +
                              ": not a valid PostgreSQL connection string (" +
                              why + ")");
    throw DatabaseError(
        ErrorKind::kFailure,
        name + ": cannot connect to the PostgreSQL server (" + why + ")");
  }
  Pq().setNoticeProcessor(conn, IgnoreNotice, nullptr);
  auto connection = std::make_unique<PostgresConnection>(conn, name);
  // A lost client (killed, its machine gone) is noticed by the server within
  // about 25 s on TCP, which ends its sessions' leases (docs/database.md).
  connection->Exec(
      "SET lock_timeout = " + std::to_string(lock_timeout_ms) +
          "; SET tcp_keepalives_idle = 10; SET tcp_keepalives_interval = 5; "
          "SET tcp_keepalives_count = 3; SET client_min_messages = warning",
      "setting up the connection");
  // The durability the SQLite back end has (WAL, synchronous = NORMAL): a
  // crash of the server's machine may lose the last commits, never corrupts,
  // and a commit does not wait for its disk flush. Unless the server, the
  // database, the role or the address set synchronous_commit themselves.
  connection->Exec(
      "DO $$ BEGIN IF (SELECT source FROM pg_settings WHERE name = "
      "'synchronous_commit') = 'default' THEN SET synchronous_commit = off; "
      "END IF; END $$",
      "setting up the connection");
  return connection;
}

}  // namespace adaptune::database::sql
