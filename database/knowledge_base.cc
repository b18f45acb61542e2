#include "database/knowledge_base.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "database/sqlite.h"

namespace adaptune::database {
namespace {

using Json = nlohmann::ordered_json;

// 'ADPT': marks a SQLite file as an adaptune knowledge base, so adaptune never
// adopts another program's database by mistake.
constexpr int32_t kApplicationId = 0x41445054;

// Migration i takes the schema from version i to i + 1. Append only; never edit
// a released step.
const char* const kMigrations[] = {
    // 0 -> 1
    R"sql(
CREATE TABLE regions (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  plant       TEXT NOT NULL,
  disturbance TEXT NOT NULL,
  reference   TEXT NOT NULL,               -- JSON object
  description TEXT NOT NULL DEFAULT '',
  definition  TEXT NOT NULL,               -- the region file (TOML)
  created     TEXT NOT NULL
);
CREATE TABLE sessions (
  id        INTEGER PRIMARY KEY,
  region_id INTEGER NOT NULL REFERENCES regions(id),
  learner   TEXT NOT NULL,
  options   TEXT NOT NULL DEFAULT '{}',    -- JSON object
  status    TEXT NOT NULL CHECK (status IN ('running', 'finished', 'failed', 'interrupted')),
  message   TEXT NOT NULL DEFAULT '',
  owner     TEXT NOT NULL DEFAULT '',      -- host:pid:process start, to tell a dead writer
  started   TEXT NOT NULL,
  finished  TEXT
);
CREATE INDEX sessions_by_region ON sessions(region_id);
CREATE TABLE trials (
  id           INTEGER PRIMARY KEY,
  session_id   INTEGER NOT NULL REFERENCES sessions(id),
  seq          INTEGER NOT NULL,
  params       TEXT NOT NULL,              -- JSON object
  metrics      TEXT NOT NULL,              -- JSON object, null for an absent metric
  objective    REAL,
  status       TEXT NOT NULL,
  message      TEXT NOT NULL DEFAULT '',
  started      TEXT NOT NULL,
  wall_seconds REAL NOT NULL,
  detail       TEXT NOT NULL DEFAULT '',   -- learner-specific JSON
  UNIQUE (session_id, seq)
);
CREATE TABLE frames (
  id              INTEGER PRIMARY KEY,
  region_id       INTEGER NOT NULL REFERENCES regions(id),
  session_id      INTEGER REFERENCES sessions(id),
  learner         TEXT NOT NULL,
  status          TEXT NOT NULL CHECK (status IN ('finished', 'partial')),
  created         TEXT NOT NULL,
  evaluations     INTEGER NOT NULL DEFAULT 0,
  initial_params  TEXT NOT NULL,
  initial_metrics TEXT NOT NULL,
  optimal_params  TEXT NOT NULL,
  optimal_metrics TEXT NOT NULL,
  rules           TEXT NOT NULL DEFAULT '',
  ilc             TEXT NOT NULL DEFAULT '',
  bounds          TEXT NOT NULL DEFAULT '',
  origin          TEXT NOT NULL DEFAULT ''
);
CREATE INDEX frames_by_region ON frames(region_id, status, id);
CREATE TABLE sensitivity (
  frame_id    INTEGER NOT NULL REFERENCES frames(id),
  parameter   TEXT NOT NULL,
  metric      TEXT NOT NULL,
  magnitude   REAL NOT NULL CHECK (magnitude >= 0),
  signed_mean REAL NOT NULL,
  samples     INTEGER NOT NULL DEFAULT 0,
  PRIMARY KEY (frame_id, parameter, metric)
);
)sql",
};
constexpr int kNumMigrations = sizeof(kMigrations) / sizeof(kMigrations[0]);
static_assert(kNumMigrations == KnowledgeBase::kSchemaVersion);

[[noreturn]] void BadInput(const std::string& message) {
  throw DatabaseError(ErrorKind::kBadInput, message);
}

// True when a read-only connection can read the file where it is (a WAL
// database needs its -shm index beside it, which a read-only folder forbids).
bool ReadableInPlace(const sql::Connection& db) {
  sqlite3_stmt* raw = nullptr;
  int rc = sqlite3_prepare_v2(db.get(), "SELECT count(*) FROM sqlite_master",
                              -1, &raw, nullptr);
  if (rc == SQLITE_OK) rc = sqlite3_step(raw);
  sqlite3_finalize(raw);
  const int primary = rc & 0xff;
  return !(primary == SQLITE_CANTOPEN || primary == SQLITE_READONLY ||
           primary == SQLITE_PERM);
}

// file:PATH?immutable=1, with the characters a URI path reserves escaped.
std::string ImmutableUri(const std::string& path) {
  std::string absolute = std::filesystem::absolute(path).string();
  std::string uri = "file:";
  for (unsigned char c : absolute) {
    if (c == '%' || c == '?' || c == '#' || c < 0x20 || c >= 0x7f) {
      char escaped[4];
      std::snprintf(escaped, sizeof(escaped), "%%%02X", c);
      uri += escaped;
    } else {
      uri += static_cast<char>(c);
    }
  }
  return uri + "?immutable=1";
}

// WAL is a setting of the file, changed outside any transaction; another
// connection that has the file open makes the change busy for a moment (the
// busy handler does not cover it), so it is retried up to the busy timeout.
void SwitchToWal(const sql::Connection& db, int busy_timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(busy_timeout_ms);
  for (;;) {
    std::string mode;
    int rc = SQLITE_OK;
    {
      sqlite3_stmt* raw = nullptr;
      rc = sqlite3_prepare_v2(db.get(), "PRAGMA journal_mode = WAL", -1, &raw,
                              nullptr);
      if (rc == SQLITE_OK) {
        rc = sqlite3_step(raw);
        if (rc == SQLITE_ROW) {
          const unsigned char* text = sqlite3_column_text(raw, 0);
          mode = text != nullptr ? reinterpret_cast<const char*>(text) : "";
          rc = SQLITE_OK;
        }
      }
      sqlite3_finalize(raw);
    }
    if (rc == SQLITE_OK && mode == "wal") return;
    const int primary = rc & 0xff;
    const bool busy = primary == SQLITE_BUSY || primary == SQLITE_LOCKED ||
                      (rc == SQLITE_OK && mode != "wal");
    if (!busy || std::chrono::steady_clock::now() >= deadline) {
      if (rc == SQLITE_OK) {
        throw DatabaseError(ErrorKind::kBusy,
                            db.path() +
                                ": switching to WAL: the database stayed in "
                                "use by another process past the busy timeout");
      }
      sql::Throw(db.get(), rc, "switching to WAL", db.path());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// Makes a new knowledge base at `path`: the schema in a private file beside
// it (closed, so its WAL is folded in and removed), then link(2) into place,
// which fails if another writer's file got there first (then that one is
// used). A kill leaves at most the private file, named .adaptune-new-*.
void CreateAtomically(const std::string& path, const OpenOptions& options) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  const std::string temp = (dir / (".adaptune-new-" + std::to_string(getpid()) +
                                   "-" + fs::path(path).filename().string()))
                               .string();
  auto remove_temp = [&temp] {
    std::error_code ec;
    for (const char* suffix : {"", "-journal", "-wal", "-shm"})
      fs::remove(temp + suffix, ec);
  };
  remove_temp();
  try {
    sql::Connection db(temp, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                       options.busy_timeout_ms, path);
    {
      sql::Transaction tx(db);
      for (int v = 0; v < KnowledgeBase::kSchemaVersion; ++v)
        db.Exec(kMigrations[v], "creating the schema");
      db.Exec("PRAGMA application_id = " + std::to_string(kApplicationId),
              "marking the file");
      db.Exec("PRAGMA user_version = " +
                  std::to_string(KnowledgeBase::kSchemaVersion),
              "recording the schema version");
      tx.Commit();
    }
    SwitchToWal(db, options.busy_timeout_ms);
  } catch (...) {
    remove_temp();
    throw;
  }
  if (::link(temp.c_str(), path.c_str()) != 0 && errno != EEXIST) {
    // A file system without hard links: the file is made in place instead
    // (the writer's transaction below), as before.
    const int error = errno;
    remove_temp();
    if (error == EPERM || error == ENOTSUP || error == EOPNOTSUPP ||
        error == EXDEV)
      return;
    throw DatabaseError(
        ErrorKind::kFailure,
        path + ": cannot create the file: " + std::strerror(error));
  }
  remove_temp();
}

// This process, as host:pid:start-time (clock ticks since boot, /proc/PID/stat
// field 22). The start time tells a live writer from a dead one whose pid was
// reused.
std::string ProcessStart(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  std::getline(in, stat);
  const auto close = stat.rfind(')');
  if (close == std::string::npos) return "";
  std::istringstream fields(stat.substr(close + 2));
  std::string field;
  for (int i = 3; i <= 22 && (fields >> field); ++i) {
  }
  return field;
}

std::string HostName() {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  return host;
}

std::string ThisOwner() {
  const pid_t pid = getpid();
  return HostName() + ":" + std::to_string(pid) + ":" + ProcessStart(pid);
}

// False only when the owner ran on this host and that process is gone.
bool OwnerAlive(const std::string& owner) {
  const auto a = owner.find(':'), b = owner.rfind(':');
  if (a == std::string::npos || a == b)
    return true;  // unknown owner: cannot tell
  if (owner.substr(0, a) != HostName()) return true;
  const pid_t pid =
      static_cast<pid_t>(std::stoll(owner.substr(a + 1, b - a - 1)));
  if (kill(pid, 0) != 0 && errno == ESRCH) return false;
  return ProcessStart(pid) == owner.substr(b + 1);
}

Json ToJson(const NamedValues& values) {
  Json j = Json::object();
  for (const auto& [k, v] : values) j[k] = v;
  return j;
}
Json ToJson(const NamedOptionals& values) {
  Json j = Json::object();
  for (const auto& [k, v] : values) j[k] = v ? Json(*v) : Json(nullptr);
  return j;
}

// Parses a stored or imported JSON object; `where` names it in errors.
Json ParseObject(const std::string& text, const std::string& where) {
  if (text.empty()) return Json::object();
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    BadInput(where + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) BadInput(where + ": must be a JSON object");
  return j;
}

NamedValues ValuesFromJson(const Json& j, const std::string& where) {
  if (!j.is_object()) BadInput(where + ": must be an object of numbers");
  NamedValues out;
  for (const auto& [k, v] : j.items()) {
    if (!v.is_number()) BadInput(where + "." + k + ": must be a number");
    out.emplace_back(k, v.get<double>());
  }
  return out;
}

NamedOptionals OptionalsFromJson(const Json& j, const std::string& where) {
  if (!j.is_object())
    BadInput(where + ": must be an object of numbers or nulls");
  NamedOptionals out;
  for (const auto& [k, v] : j.items()) {
    if (v.is_null()) {
      out.emplace_back(k, std::nullopt);
    } else if (v.is_number()) {
      out.emplace_back(k, v.get<double>());
    } else {
      BadInput(where + "." + k + ": must be a number or null");
    }
  }
  return out;
}

std::string Dump(const Json& j) { return j.dump(); }

}  // namespace

std::string ToString(SessionStatus status) {
  switch (status) {
    case SessionStatus::kRunning:
      return "running";
    case SessionStatus::kFinished:
      return "finished";
    case SessionStatus::kFailed:
      return "failed";
    case SessionStatus::kInterrupted:
      return "interrupted";
  }
  return "running";
}

bool FromString(const std::string& text, SessionStatus* status) {
  for (auto s : {SessionStatus::kRunning, SessionStatus::kFinished,
                 SessionStatus::kFailed, SessionStatus::kInterrupted}) {
    if (ToString(s) == text) {
      *status = s;
      return true;
    }
  }
  return false;
}

std::string ToString(FrameStatus status) {
  return status == FrameStatus::kFinished ? "finished" : "partial";
}

bool FromString(const std::string& text, FrameStatus* status) {
  if (text == "finished") {
    *status = FrameStatus::kFinished;
  } else if (text == "partial") {
    *status = FrameStatus::kPartial;
  } else {
    return false;
  }
  return true;
}

std::string NowUtc() {
  const auto now = std::chrono::system_clock::now();
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      now.time_since_epoch())
                      .count() %
                  1000;
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ",
                tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
                tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buffer;
}

struct KnowledgeBase::Impl {
  sql::Connection db;
  bool read_only = false;
  int version = 0;
  int batch_depth = 0;
  std::string owner;

  int64_t ScalarInt(const char* query) const {
    sql::Statement s(db, query);
    return s.Step() ? s.Int(0) : 0;
  }

  SessionStatus EffectiveStatus(const std::string& stored,
                                const std::string& owner_text) const {
    SessionStatus status = SessionStatus::kRunning;
    FromString(stored, &status);
    if (status == SessionStatus::kRunning && !OwnerAlive(owner_text))
      return SessionStatus::kInterrupted;
    return status;
  }

  void MarkDeadSessions() {
    std::vector<int64_t> dead;
    {
      sql::Statement s(
          db, "SELECT id, owner FROM sessions WHERE status = 'running'");
      while (s.Step()) {
        if (!OwnerAlive(s.Text(1))) dead.push_back(s.Int(0));
      }
    }
    for (int64_t id : dead) {
      sql::Statement u(db,
                       "UPDATE sessions SET status = 'interrupted', finished = "
                       "?1, message = ?2 "
                       "WHERE id = ?3 AND status = 'running'");
      u.Bind(1, NowUtc())
          .Bind(2,
                std::string("the process running it ended before closing it"))
          .Bind(3, id)
          .Run();
    }
  }

  FrameRecord ReadFrame(sql::Statement& s) const;
  std::vector<FrameRecord> QueryFrames(
      const std::string& where_sql,
      const std::optional<std::string>& text,
      const std::optional<int64_t>& number) const;
};

KnowledgeBase::KnowledgeBase(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
KnowledgeBase::~KnowledgeBase() = default;
KnowledgeBase::KnowledgeBase(KnowledgeBase&&) noexcept = default;
KnowledgeBase& KnowledgeBase::operator=(KnowledgeBase&&) noexcept = default;

KnowledgeBase KnowledgeBase::Open(const std::string& path,
                                  const OpenOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) BadInput("the database path is empty");
  if (fs::is_directory(path, ec))
    BadInput(path + ": is a directory, not a database file");
  const bool exists = fs::exists(path, ec);
  if (exists && !fs::is_regular_file(path, ec)) {
    BadInput(path +
             ": not a regular file (a device, FIFO or socket cannot hold a "
             "knowledge base)");
  }
  if (options.read_only && !exists) {
    BadInput(path +
             ": no knowledge database here (a learning session or `simulate "
             "--record` creates one)");
  }
  // A file without write permission bits is read-only even for root, who
  // access() would let through.
  const auto perms = fs::status(path, ec).permissions();
  const bool no_write_bits =
      (perms & (fs::perms::owner_write | fs::perms::group_write |
                fs::perms::others_write)) == fs::perms::none;
  if (!options.read_only && exists &&
      (no_write_bits || access(path.c_str(), W_OK) != 0)) {
    BadInput(path + ": the database file is read-only");
  }
  // A new knowledge base is made whole beside the path and linked into
  // place, so that a kill at any moment leaves no file or a complete one,
  // never an empty or half-made one; a writer that meets one another made
  // first opens that.
  // (":memory:" is SQLite's in-memory database: nothing to make on disk.)
  const bool in_memory = path == ":memory:";
  if (!options.read_only && !exists && !in_memory)
    CreateAtomically(path, options);
  auto impl = std::make_unique<Impl>();
  impl->read_only = options.read_only;
  const int flags = options.read_only
                        ? SQLITE_OPEN_READONLY
                        : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  impl->db = sql::Connection(path, flags, options.busy_timeout_ms);
  if (options.read_only && !ReadableInPlace(impl->db)) {
    // On read-only media or in a folder this process cannot write, SQLite
    // cannot make the WAL index beside the file; nobody can be writing it
    // there either, so it is opened as immutable (a WAL left behind
    // unchecked is then not read: the last writer's close folds it in).
    impl->db = sql::Connection(ImmutableUri(path),
                               SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                               options.busy_timeout_ms, path);
  }
  const sql::Connection& db = impl->db;
  if (!options.read_only && sqlite3_db_readonly(db.get(), "main") == 1) {
    BadInput(path +
             ": the database cannot be written (read-only file or folder)");
  }

  // What is this file? Reading the header is where a non-database or a
  // truncated file shows itself. A writer reads it and creates or migrates the
  // schema inside one BEGIN IMMEDIATE, so writers meeting on a new file take
  // turns (under the busy timeout) instead of seeing each other's half-made
  // schema.
  auto inspect = [&](int64_t* version) {
    const int64_t app_id = impl->ScalarInt("PRAGMA application_id");
    *version = impl->ScalarInt("PRAGMA user_version");
    const int64_t objects =
        impl->ScalarInt("SELECT count(*) FROM sqlite_master");
    const bool fresh = app_id == 0 && *version == 0 && objects == 0;
    if (!fresh && app_id != kApplicationId) {
      BadInput(path +
               ": a SQLite database, but not an adaptune knowledge base "
               "(application_id " +
               std::to_string(app_id) + "); adaptune leaves it untouched");
    }
    if (*version > kSchemaVersion) {
      BadInput(path + ": written by a newer adaptune (schema " +
               std::to_string(*version) + "; this one knows up to " +
               std::to_string(kSchemaVersion) +
               "); adaptune leaves it untouched");
    }
    return fresh;
  };
  int64_t version = 0;
  if (options.read_only) {
    const bool fresh = inspect(&version);
    if (fresh || version < kSchemaVersion) {
      BadInput(path + (fresh ? ": an empty file, not yet a knowledge base"
                             : ": an older schema; run any writing command "
                               "once to migrate it"));
    }
  } else {
    {
      sql::Transaction tx(db);
      inspect(&version);
      for (int v = static_cast<int>(version); v < kSchemaVersion; ++v) {
        db.Exec(kMigrations[v], "migrating the schema");
      }
      if (version < kSchemaVersion) {
        db.Exec("PRAGMA application_id = " + std::to_string(kApplicationId),
                "marking the file");
        db.Exec("PRAGMA user_version = " + std::to_string(kSchemaVersion),
                "recording the schema version");
      }
      tx.Commit();
      version = kSchemaVersion;
    }
    if (!in_memory) SwitchToWal(db, options.busy_timeout_ms);
    db.Exec("PRAGMA synchronous = NORMAL", "setting synchronous");
  }
  db.Exec("PRAGMA foreign_keys = ON", "enabling foreign keys");
  impl->version = static_cast<int>(version);
  impl->owner = ThisOwner();
  if (!options.read_only) impl->MarkDeadSessions();
  return KnowledgeBase(std::move(impl));
}

const std::string& KnowledgeBase::path() const { return impl_->db.path(); }
int KnowledgeBase::schema_version() const { return impl_->version; }

std::string KnowledgeBase::IntegrityCheck() const {
  sql::Statement s(impl_->db, "PRAGMA integrity_check");
  std::string out;
  while (s.Step()) {
    if (!out.empty()) out += '\n';
    out += s.Text(0);
  }
  return out;
}

namespace {
// A definition's keys and values: the TOML text without comments and blank
// lines (a '#' inside a quoted string is kept), so that a changed comment in
// adaptune's region writer does not make a stored region "different".
std::string DefinitionContent(const std::string& text) {
  std::string out, line;
  auto flush = [&out, &line] {
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t'))
      line.pop_back();
    if (!line.empty()) out += line + '\n';
    line.clear();
  };
  char quote = 0;
  bool comment = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      flush();
      quote = 0;
      comment = false;
      continue;
    }
    if (comment) continue;
    if (quote != 0) {
      if (c == '\\' && quote == '"' && i + 1 < text.size()) {
        line += c;
        line += text[++i];
        continue;
      }
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#') {
      comment = true;
      continue;
    }
    line += c;
  }
  flush();
  return out;
}
}  // namespace

bool SameDefinition(const std::string& a, const std::string& b) {
  return DefinitionContent(a) == DefinitionContent(b);
}

namespace {
// A definition's keys as dotted paths with their values, in order ("[[t]]"
// tables numbered), from the text DefinitionContent leaves.
std::vector<std::pair<std::string, std::string>> DefinitionKeys(
    const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  std::map<std::string, int> arrays;
  std::string section;
  std::istringstream lines(DefinitionContent(text));
  for (std::string line; std::getline(lines, line);) {
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    line = line.substr(first);
    if (line.rfind("[[", 0) == 0) {
      const std::string name = line.substr(2, line.find("]]") - 2);
      section = name + "[" + std::to_string(++arrays[name]) + "]";
    } else if (line[0] == '[') {
      section = line.substr(1, line.find(']') - 1);
    } else if (const auto eq = line.find('='); eq != std::string::npos) {
      std::string key = line.substr(0, eq), value = line.substr(eq + 1);
      while (!key.empty() && key.back() == ' ') key.pop_back();
      while (!value.empty() && value.front() == ' ') value.erase(0, 1);
      out.emplace_back(section.empty() ? key : section + "." + key, value);
    }
  }
  return out;
}
}  // namespace

std::string DefinitionDifference(const std::string& stored,
                                 const std::string& given) {
  const auto a = DefinitionKeys(stored), b = DefinitionKeys(given);
  std::map<std::string, std::string> in_stored(a.begin(), a.end());
  std::map<std::string, std::string> in_given(b.begin(), b.end());
  for (const auto& [key, value] : b) {
    const auto it = in_stored.find(key);
    if (it == in_stored.end())
      return "key '" + key + "' is not in the stored region";
    if (it->second != value)
      return "key '" + key + "' is " + value + " here, " + it->second +
             " in the knowledge base";
  }
  for (const auto& [key, value] : a) {
    if (in_given.count(key) == 0)
      return "key '" + key + "' = " + value +
             " in the knowledge base is missing here";
  }
  return "the same keys and values, in another order";
}

int64_t KnowledgeBase::EnsureRegion(const RegionRecord& r) {
  if (r.name.empty()) BadInput("a region needs a name");
  ParseObject(r.reference_json, "region '" + r.name + "' reference");
  // Looking the name up and inserting it are one transaction: two writers
  // adding the same new region take turns, and the second finds the first's.
  std::optional<sql::Transaction> tx;
  if (impl_->batch_depth == 0) tx.emplace(impl_->db);
  if (auto existing = FindRegion(r.name)) {
    if (!SameDefinition(existing->definition, r.definition) ||
        existing->plant != r.plant || existing->disturbance != r.disturbance) {
      BadInput("region '" + r.name + "' is already in " + path() +
               " with a different definition (" +
               DefinitionDifference(existing->definition, r.definition) +
               "); give the changed region another name");
    }
    if (tx) tx->Commit();
    return existing->id;
  }
  sql::Statement s(impl_->db,
                   "INSERT INTO regions (name, plant, disturbance, reference, "
                   "description, definition, created) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
  s.Bind(1, r.name)
      .Bind(2, r.plant)
      .Bind(3, r.disturbance)
      .Bind(4, r.reference_json);
  s.Bind(5, r.description)
      .Bind(6, r.definition)
      .Bind(7, r.created.empty() ? NowUtc() : r.created);
  s.Run();
  const int64_t id = sqlite3_last_insert_rowid(impl_->db.get());
  if (tx) tx->Commit();
  return id;
}

namespace {
RegionRecord ReadRegion(const sql::Statement& s) {
  RegionRecord r;
  r.id = s.Int(0);
  r.name = s.Text(1);
  r.plant = s.Text(2);
  r.disturbance = s.Text(3);
  r.reference_json = s.Text(4);
  r.description = s.Text(5);
  r.definition = s.Text(6);
  r.created = s.Text(7);
  return r;
}
constexpr const char* kRegionColumns =
    "SELECT id, name, plant, disturbance, reference, description, definition, "
    "created FROM regions ";
}  // namespace

std::optional<RegionRecord> KnowledgeBase::FindRegion(
    const std::string& name) const {
  sql::Statement s(impl_->db,
                   (std::string(kRegionColumns) + "WHERE name = ?1").c_str());
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  return ReadRegion(s);
}

std::vector<RegionRecord> KnowledgeBase::ListRegions() const {
  sql::Statement s(impl_->db,
                   (std::string(kRegionColumns) + "ORDER BY id").c_str());
  std::vector<RegionRecord> out;
  while (s.Step()) out.push_back(ReadRegion(s));
  return out;
}

int64_t KnowledgeBase::BeginSession(int64_t region_id,
                                    const std::string& learner,
                                    const std::string& options_json) {
  ParseObject(options_json, "session options");
  sql::Statement s(impl_->db,
                   "INSERT INTO sessions (region_id, learner, options, status, "
                   "owner, started) "
                   "VALUES (?1, ?2, ?3, 'running', ?4, ?5)");
  s.Bind(1, region_id)
      .Bind(2, learner)
      .Bind(3, options_json.empty() ? std::string("{}") : options_json);
  s.Bind(4, impl_->owner).Bind(5, NowUtc());
  s.Run();
  return sqlite3_last_insert_rowid(impl_->db.get());
}

void KnowledgeBase::EndSession(int64_t session_id,
                               SessionStatus status,
                               const std::string& message) {
  sql::Statement s(impl_->db,
                   "UPDATE sessions SET status = ?1, message = ?2, finished = "
                   "?3 WHERE id = ?4");
  s.Bind(1, ToString(status))
      .Bind(2, message)
      .Bind(3, NowUtc())
      .Bind(4, session_id);
  s.Run();
  if (sqlite3_changes(impl_->db.get()) != 1)
    BadInput("no session " + std::to_string(session_id));
}

void KnowledgeBase::ResumeSession(int64_t session_id,
                                  const std::string& options_json,
                                  bool reopen_finished) {
  if (!options_json.empty()) ParseObject(options_json, "session options");
  const auto session = GetSession(session_id);
  if (!session)
    BadInput("no session " + std::to_string(session_id) + " in " + path());
  if (session->status == SessionStatus::kFinished && !reopen_finished) {
    BadInput("session " + std::to_string(session_id) +
             " has finished; there is nothing to resume");
  }
  if (session->status == SessionStatus::kRunning) {
    BadInput("session " + std::to_string(session_id) +
             " is still running in another process");
  }
  sql::Statement s(impl_->db,
                   "UPDATE sessions SET status = 'running', owner = ?1, "
                   "finished = NULL, message = ?2, options = ?3 WHERE id = ?4 "
                   "AND status <> 'running'");
  s.Bind(1, impl_->owner)
      .Bind(2, std::string("resumed"))
      .Bind(3, options_json.empty() ? session->options_json : options_json)
      .Bind(4, session_id)
      .Run();
  if (sqlite3_changes(impl_->db.get()) != 1) {
    BadInput("session " + std::to_string(session_id) +
             " was taken over by another process");
  }
}

int64_t KnowledgeBase::FinishSession(int64_t session_id,
                                     const FrameRecord& frame,
                                     const std::string& message) {
  Batch batch = BeginBatch();
  {
    sql::Statement d(impl_->db,
                     "DELETE FROM sensitivity WHERE frame_id IN (SELECT id "
                     "FROM frames WHERE session_id = ?1)");
    d.Bind(1, session_id).Run();
    sql::Statement f(impl_->db, "DELETE FROM frames WHERE session_id = ?1");
    f.Bind(1, session_id).Run();
  }
  const int64_t id = AddFrame(frame);
  EndSession(session_id, SessionStatus::kFinished, message);
  batch.Commit();
  return id;
}

namespace {
constexpr const char* kSessionColumns =
    "SELECT s.id, s.region_id, r.name, s.learner, s.options, s.status, "
    "s.message, s.started, "
    "coalesce(s.finished, ''), (SELECT count(*) FROM trials t WHERE "
    "t.session_id = s.id), s.owner "
    "FROM sessions s JOIN regions r ON r.id = s.region_id ";
}  // namespace

std::optional<SessionRecord> KnowledgeBase::GetSession(
    int64_t session_id) const {
  sql::Statement s(impl_->db,
                   (std::string(kSessionColumns) + "WHERE s.id = ?1").c_str());
  s.Bind(1, session_id);
  if (!s.Step()) return std::nullopt;
  SessionRecord r{s.Int(0),  s.Int(1),
                  s.Text(2), s.Text(3),
                  s.Text(4), impl_->EffectiveStatus(s.Text(5), s.Text(10)),
                  s.Text(6), s.Text(7),
                  s.Text(8), s.Int(9)};
  return r;
}

std::vector<SessionRecord> KnowledgeBase::ListSessions() const {
  sql::Statement s(impl_->db,
                   (std::string(kSessionColumns) + "ORDER BY s.id").c_str());
  std::vector<SessionRecord> out;
  while (s.Step()) {
    out.push_back({s.Int(0), s.Int(1), s.Text(2), s.Text(3), s.Text(4),
                   impl_->EffectiveStatus(s.Text(5), s.Text(10)), s.Text(6),
                   s.Text(7), s.Text(8), s.Int(9)});
  }
  return out;
}

int64_t KnowledgeBase::AddTrial(const TrialRecord& t) {
  if (t.objective && !std::isfinite(*t.objective))
    BadInput("a trial's objective must be finite or absent");
  sql::Statement s(
      impl_->db,
      "INSERT INTO trials (session_id, seq, params, metrics, objective, "
      "status, message, started, "
      "wall_seconds, detail) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)");
  s.Bind(1, t.session_id)
      .Bind(2, t.seq)
      .Bind(3, Dump(ToJson(t.params)))
      .Bind(4, Dump(ToJson(t.metrics)));
  s.Bind(5, t.objective)
      .Bind(6, t.status)
      .Bind(7, t.message)
      .Bind(8, t.started.empty() ? NowUtc() : t.started);
  s.Bind(9, t.wall_seconds).Bind(10, t.detail_json);
  s.Run();
  return sqlite3_last_insert_rowid(impl_->db.get());
}

std::vector<TrialRecord> KnowledgeBase::ListTrials(int64_t session_id) const {
  sql::Statement s(impl_->db,
                   "SELECT id, session_id, seq, params, metrics, objective, "
                   "status, message, started, wall_seconds, "
                   "detail FROM trials WHERE session_id = ?1 ORDER BY seq");
  s.Bind(1, session_id);
  std::vector<TrialRecord> out;
  while (s.Step()) {
    TrialRecord t;
    t.id = s.Int(0);
    t.session_id = s.Int(1);
    t.seq = s.Int(2);
    t.params =
        ValuesFromJson(ParseObject(s.Text(3), "trial params"), "trial params");
    t.metrics = OptionalsFromJson(ParseObject(s.Text(4), "trial metrics"),
                                  "trial metrics");
    t.objective = s.OptionalDouble(5);
    t.status = s.Text(6);
    t.message = s.Text(7);
    t.started = s.Text(8);
    t.wall_seconds = s.Double(9);
    t.detail_json = s.Text(10);
    out.push_back(std::move(t));
  }
  return out;
}

int64_t KnowledgeBase::AddFrame(const FrameRecord& f) {
  for (const auto& e : f.sensitivity) {
    if (!(e.magnitude >= 0.0) || !std::isfinite(e.magnitude) ||
        !std::isfinite(e.signed_mean)) {
      BadInput("sensitivity of " + e.metric + " to " + e.parameter +
               ": magnitude must be finite and >= 0");
    }
  }
  const bool own = impl_->batch_depth == 0;
  std::optional<sql::Transaction> tx;
  if (own) tx.emplace(impl_->db);
  sql::Statement s(
      impl_->db,
      "INSERT INTO frames (region_id, session_id, learner, status, created, "
      "evaluations, initial_params, "
      "initial_metrics, optimal_params, optimal_metrics, rules, ilc, bounds, "
      "origin) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)");
  s.Bind(1, f.region_id)
      .Bind(2, f.session_id)
      .Bind(3, f.learner)
      .Bind(4, ToString(f.status));
  s.Bind(5, f.created.empty() ? NowUtc() : f.created).Bind(6, f.evaluations);
  s.Bind(7, Dump(ToJson(f.initial_params)))
      .Bind(8, Dump(ToJson(f.initial_metrics)));
  s.Bind(9, Dump(ToJson(f.optimal_params)))
      .Bind(10, Dump(ToJson(f.optimal_metrics)));
  s.Bind(11, f.rules)
      .Bind(12, f.ilc_json)
      .Bind(13, f.bounds_json)
      .Bind(14, f.origin);
  s.Run();
  const int64_t id = sqlite3_last_insert_rowid(impl_->db.get());
  sql::Statement e(impl_->db,
                   "INSERT INTO sensitivity (frame_id, parameter, metric, "
                   "magnitude, signed_mean, samples) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  for (const auto& entry : f.sensitivity) {
    e.Reset();
    e.Bind(1, id)
        .Bind(2, entry.parameter)
        .Bind(3, entry.metric)
        .Bind(4, entry.magnitude);
    e.Bind(5, entry.signed_mean).Bind(6, entry.samples);
    e.Run();
  }
  if (tx) tx->Commit();
  return id;
}

namespace {
constexpr const char* kFrameColumns =
    "SELECT f.id, f.region_id, r.name, f.session_id, f.learner, f.status, "
    "f.created, f.evaluations, "
    "f.initial_params, f.initial_metrics, f.optimal_params, f.optimal_metrics, "
    "f.rules, f.ilc, f.bounds, f.origin "
    "FROM frames f JOIN regions r ON r.id = f.region_id ";
}  // namespace

FrameRecord KnowledgeBase::Impl::ReadFrame(sql::Statement& s) const {
  FrameRecord f;
  f.id = s.Int(0);
  f.region_id = s.Int(1);
  f.region = s.Text(2);
  f.session_id = s.OptionalInt(3);
  f.learner = s.Text(4);
  FromString(s.Text(5), &f.status);
  f.created = s.Text(6);
  f.evaluations = s.Int(7);
  f.initial_params =
      ValuesFromJson(ParseObject(s.Text(8), "frame"), "frame initial params");
  f.initial_metrics = OptionalsFromJson(ParseObject(s.Text(9), "frame"),
                                        "frame initial metrics");
  f.optimal_params =
      ValuesFromJson(ParseObject(s.Text(10), "frame"), "frame optimal params");
  f.optimal_metrics = OptionalsFromJson(ParseObject(s.Text(11), "frame"),
                                        "frame optimal metrics");
  f.rules = s.Text(12);
  f.ilc_json = s.Text(13);
  f.bounds_json = s.Text(14);
  f.origin = s.Text(15);
  sql::Statement e(db,
                   "SELECT parameter, metric, magnitude, signed_mean, samples "
                   "FROM sensitivity WHERE frame_id = ?1 "
                   "ORDER BY rowid");
  e.Bind(1, f.id);
  while (e.Step())
    f.sensitivity.push_back(
        {e.Text(0), e.Text(1), e.Double(2), e.Double(3), e.Int(4)});
  return f;
}

std::vector<FrameRecord> KnowledgeBase::Impl::QueryFrames(
    const std::string& where_sql,
    const std::optional<std::string>& text,
    const std::optional<int64_t>& number) const {
  sql::Statement s(db, (std::string(kFrameColumns) + where_sql).c_str());
  if (text) s.Bind(1, *text);
  if (number) s.Bind(text ? 2 : 1, *number);
  std::vector<FrameRecord> out;
  while (s.Step()) out.push_back(ReadFrame(s));
  return out;
}

std::optional<FrameRecord> KnowledgeBase::GetFrame(int64_t frame_id) const {
  auto frames = impl_->QueryFrames("WHERE f.id = ?1", std::nullopt, frame_id);
  if (frames.empty()) return std::nullopt;
  return frames.front();
}

std::vector<FrameRecord> KnowledgeBase::ListFrames(
    const std::optional<std::string>& region) const {
  return region
             ? impl_->QueryFrames("WHERE r.name = ?1 ORDER BY f.id", region,
                                  std::nullopt)
             : impl_->QueryFrames("ORDER BY f.id", std::nullopt, std::nullopt);
}

std::optional<FrameRecord> KnowledgeBase::CurrentFrame(
    const std::string& region,
    const std::optional<std::string>& learner) const {
  std::vector<FrameRecord> frames;
  if (learner) {
    sql::Statement s(
        impl_->db,
        (std::string(kFrameColumns) +
         "WHERE r.name = ?1 AND f.learner = ?2 AND f.status = 'finished' "
         "ORDER BY f.id DESC LIMIT 1")
            .c_str());
    s.Bind(1, region).Bind(2, *learner);
    if (s.Step()) frames.push_back(impl_->ReadFrame(s));
  } else {
    frames = impl_->QueryFrames(
        "WHERE r.name = ?1 AND f.status = 'finished' ORDER BY f.id DESC LIMIT "
        "1",
        region, std::nullopt);
  }
  if (frames.empty()) return std::nullopt;
  return frames.front();
}

KnowledgeBase::Batch::Batch(KnowledgeBase* kb) : kb_(kb) {
  kb_->impl_->db.Exec("BEGIN IMMEDIATE", "starting a write batch");
  ++kb_->impl_->batch_depth;
}

KnowledgeBase::Batch::Batch(Batch&& other) noexcept
    : kb_(other.kb_), open_(std::exchange(other.open_, false)) {}

KnowledgeBase::Batch::~Batch() {
  if (!open_) return;
  --kb_->impl_->batch_depth;
  sqlite3_exec(kb_->impl_->db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void KnowledgeBase::Batch::Commit() {
  if (!open_) return;
  kb_->impl_->db.Exec("COMMIT", "committing a write batch");
  --kb_->impl_->batch_depth;
  open_ = false;
}

KnowledgeBase::Batch KnowledgeBase::BeginBatch() {
  if (impl_->batch_depth > 0)
    throw DatabaseError(ErrorKind::kFailure, "a write batch is already open");
  return Batch(this);
}

// ---- Export / import
// -------------------------------------------------------------------------------

namespace {

constexpr const char* kExportFormat = "adaptune-knowledge";
constexpr int kExportVersion = 1;

Json RegionJson(const RegionRecord& r) {
  return Json{{"name", r.name},
              {"plant", r.plant},
              {"disturbance", r.disturbance},
              {"reference", ParseObject(r.reference_json, "region reference")},
              {"description", r.description},
              {"definition", r.definition},
              {"created", r.created}};
}

Json FrameJson(const FrameRecord& f) {
  Json sensitivity = Json::object(), signed_mean = Json::object(),
       samples = Json::object();
  for (const auto& e : f.sensitivity) {
    sensitivity[e.parameter][e.metric] = e.magnitude;
    signed_mean[e.parameter][e.metric] = e.signed_mean;
    samples[e.parameter][e.metric] = e.samples;
  }
  Json j{{"id", f.id},
         {"region", f.region},
         {"learner", f.learner},
         {"status", ToString(f.status)},
         {"created", f.created},
         {"evaluations", f.evaluations},
         {"initial",
          {{"params", ToJson(f.initial_params)},
           {"metrics", ToJson(f.initial_metrics)}}},
         {"optimal",
          {{"params", ToJson(f.optimal_params)},
           {"metrics", ToJson(f.optimal_metrics)}}},
         {"sensitivity", sensitivity},
         {"signed_mean", signed_mean},
         {"samples", samples},
         {"rules", f.rules},
         {"ilc", f.ilc_json.empty() ? Json(nullptr) : Json::parse(f.ilc_json)},
         {"bounds",
          f.bounds_json.empty() ? Json(nullptr) : Json::parse(f.bounds_json)},
         {"origin", f.origin}};
  return j;
}

// What identifies a frame across knowledge bases: its region and content,
// not its id or where it was imported from.
std::string Fingerprint(const FrameRecord& f) {
  Json j = FrameJson(f);
  j.erase("id");
  j.erase("origin");
  return j.dump();
}

const Json& Member(const Json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    BadInput(where + ": missing \"" + key + "\"");
  return j.at(key);
}

std::string StringMember(const Json& j,
                         const char* key,
                         const std::string& where,
                         bool required = true) {
  if (!j.contains(key)) {
    if (required) BadInput(where + ": missing \"" + key + "\"");
    return "";
  }
  if (!j.at(key).is_string())
    BadInput(where + "." + key + ": must be a string");
  return j.at(key).get<std::string>();
}

}  // namespace

std::string KnowledgeBase::ExportJson(
    const std::optional<std::string>& region,
    const std::optional<int64_t>& frame) const {
  std::vector<FrameRecord> frames;
  if (frame) {
    auto f = GetFrame(*frame);
    if (!f) BadInput("no frame " + std::to_string(*frame) + " in " + path());
    frames.push_back(*f);
  } else {
    if (region && !FindRegion(*region))
      BadInput("no region '" + *region + "' in " + path());
    frames = ListFrames(region);
  }
  std::set<std::string> wanted;
  for (const auto& f : frames) wanted.insert(f.region);
  if (region) wanted.insert(*region);
  Json regions = Json::array();
  for (const auto& r : ListRegions()) {
    if ((!region && !frame) || wanted.count(r.name) != 0)
      regions.push_back(RegionJson(r));
  }
  Json out_frames = Json::array();
  for (const auto& f : frames) out_frames.push_back(FrameJson(f));
  Json doc{{"format", kExportFormat}, {"version", kExportVersion},
           {"exported", NowUtc()},    {"source", path()},
           {"regions", regions},      {"frames", out_frames}};
  return doc.dump(2) + "\n";
}

ImportSummary KnowledgeBase::ImportJson(const std::string& text,
                                        const std::string& source) {
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // parse_error, and out_of_range for a number too large for a double.
    BadInput(source + ": not valid JSON (" + e.what() + ")");
  }
  if (!doc.is_object())
    BadInput(source + ": the document must be a JSON object");
  if (StringMember(doc, "format", source) != kExportFormat) {
    BadInput(source + ".format: expected \"" + std::string(kExportFormat) +
             "\"");
  }
  const Json& version = Member(doc, "version", source);
  if (!version.is_number_integer() || version.get<int>() > kExportVersion) {
    BadInput(source + ".version: this adaptune reads export version " +
             std::to_string(kExportVersion));
  }
  const Json& regions = Member(doc, "regions", source);
  const Json& frames = Member(doc, "frames", source);
  if (!regions.is_array()) BadInput(source + ".regions: must be an array");
  if (!frames.is_array()) BadInput(source + ".frames: must be an array");

  ImportSummary summary;
  Batch batch = BeginBatch();  // one transaction: all or nothing
  std::map<std::string, std::set<std::string>> fingerprints;  // by region
  std::map<std::string, int64_t> region_ids;
  for (size_t i = 0; i < regions.size(); ++i) {
    const std::string where = source + ".regions[" + std::to_string(i) + "]";
    const Json& r = regions[i];
    if (!r.is_object()) BadInput(where + ": must be an object");
    RegionRecord rec;
    rec.name = StringMember(r, "name", where);
    rec.plant = StringMember(r, "plant", where);
    rec.disturbance = StringMember(r, "disturbance", where);
    const Json& reference = Member(r, "reference", where);
    if (!reference.is_object())
      BadInput(where + ".reference: must be an object");
    rec.reference_json = reference.dump();
    rec.description = StringMember(r, "description", where, false);
    rec.definition = StringMember(r, "definition", where);
    rec.created = StringMember(r, "created", where, false);
    if (region_ids.count(rec.name) != 0)
      BadInput(where + ".name: region '" + rec.name + "' appears twice");
    const bool existed = FindRegion(rec.name).has_value();
    try {
      region_ids[rec.name] = EnsureRegion(rec);
    } catch (const DatabaseError& e) {
      BadInput(where + ": " + e.what());
    }
    ++(existed ? summary.regions_matched : summary.regions_added);
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string where = source + ".frames[" + std::to_string(i) + "]";
    const Json& f = frames[i];
    if (!f.is_object()) BadInput(where + ": must be an object");
    FrameRecord rec;
    rec.region = StringMember(f, "region", where);
    if (region_ids.count(rec.region) == 0) {
      auto known = FindRegion(rec.region);
      if (!known)
        BadInput(where + ".region: '" + rec.region +
                 "' is neither in the file nor in " + path());
      region_ids[rec.region] = known->id;
    }
    rec.region_id = region_ids[rec.region];
    rec.learner = StringMember(f, "learner", where);
    if (!FromString(StringMember(f, "status", where), &rec.status)) {
      BadInput(where + ".status: must be \"finished\" or \"partial\"");
    }
    rec.created = StringMember(f, "created", where, false);
    if (f.contains("evaluations")) {
      if (!f["evaluations"].is_number_integer() ||
          f["evaluations"].get<int64_t>() < 0) {
        BadInput(where + ".evaluations: must be a non-negative integer");
      }
      rec.evaluations = f["evaluations"].get<int64_t>();
    }
    for (const char* part : {"initial", "optimal"}) {
      const std::string at = where + "." + part;
      const Json& p = Member(f, part, where);
      NamedValues params =
          ValuesFromJson(Member(p, "params", at), at + ".params");
      NamedOptionals metrics =
          OptionalsFromJson(Member(p, "metrics", at), at + ".metrics");
      if (std::string(part) == "initial") {
        rec.initial_params = std::move(params);
        rec.initial_metrics = std::move(metrics);
      } else {
        rec.optimal_params = std::move(params);
        rec.optimal_metrics = std::move(metrics);
      }
    }
    const Json& sensitivity = Member(f, "sensitivity", where);
    const Json empty = Json::object();
    const Json& signed_mean =
        f.contains("signed_mean") ? f["signed_mean"] : empty;
    const Json& samples = f.contains("samples") ? f["samples"] : empty;
    if (!sensitivity.is_object())
      BadInput(where + ".sensitivity: must be an object");
    for (const auto& [param, row] : sensitivity.items()) {
      if (!row.is_object())
        BadInput(where + ".sensitivity." + param + ": must be an object");
      for (const auto& [metric, value] : row.items()) {
        const std::string at = where + ".sensitivity." + param + "." + metric;
        if (!value.is_number() || !(value.get<double>() >= 0.0))
          BadInput(at + ": must be a number >= 0");
        SensitivityEntry e{param, metric, value.get<double>(), 0.0, 0};
        if (signed_mean.contains(param) &&
            signed_mean[param].contains(metric)) {
          if (!signed_mean[param][metric].is_number()) {
            BadInput(where + ".signed_mean." + param + "." + metric +
                     ": must be a number");
          }
          e.signed_mean = signed_mean[param][metric].get<double>();
        }
        if (samples.contains(param) && samples[param].contains(metric)) {
          if (!samples[param][metric].is_number_integer()) {
            BadInput(where + ".samples." + param + "." + metric +
                     ": must be an integer");
          }
          e.samples = samples[param][metric].get<int64_t>();
        }
        rec.sensitivity.push_back(e);
      }
    }
    rec.rules = StringMember(f, "rules", where, false);
    for (const char* part : {"ilc", "bounds"}) {
      if (f.contains(part) && !f[part].is_null()) {
        (std::string(part) == "ilc" ? rec.ilc_json : rec.bounds_json) =
            f[part].dump();
      }
    }
    rec.origin = "imported from " + StringMember(doc, "source", source, false) +
                 (f.contains("id") && f["id"].is_number_integer()
                      ? " frame " + std::to_string(f["id"].get<int64_t>())
                      : "");
    // A frame already here (the same region and content, whatever its id and
    // origin) is not added again: importing a file twice is a no-op.
    auto& known = fingerprints[rec.region];
    if (known.empty()) {
      known.insert("");  // marks the region's frames as read
      for (const auto& existing : ListFrames(rec.region))
        known.insert(Fingerprint(existing));
    }
    if (!known.insert(Fingerprint(rec)).second) {
      ++summary.frames_present;
      continue;
    }
    summary.frame_ids.push_back(AddFrame(rec));
    ++summary.frames_added;
  }
  batch.Commit();
  return summary;
}

}  // namespace adaptune::database
