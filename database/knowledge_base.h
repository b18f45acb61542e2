#pragma once
// adaptune's knowledge base: one SQLite file (or one PostgreSQL database that
// many machines share, the same schema) holding operating regions,
// learning sessions, the trials (experiments) of each session journaled one by
// one, and the frames learned per region (Gao et al. section 6: S_opt, its
// metrics and the sensitivity table, plus the generated rules and room for the
// ILC and uncertainty learners). Every learner writes through this one
// structure: a new learner adds rows, not tables. The schema and its migrations
// are in knowledge_base.cc; docs/database.md describes them.
//
// Durability: WAL journal, synchronous = NORMAL, one transaction per trial. A
// process killed at any instant leaves a consistent file that keeps every
// committed trial; a power cut may lose the last commits but never corrupts the
// file (SQLite's guarantee for WAL + NORMAL).

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace adaptune::database {

enum class ErrorKind {
  kBadInput,  // not a database, corrupt, read-only, a directory, newer schema,
              // bad import: exit 2
  kBusy,      // another writer held the lock past the busy timeout
  kFailure,   // anything else (disk full, I/O error)
};

class DatabaseError : public std::runtime_error {
 public:
  DatabaseError(ErrorKind kind, const std::string& what)
      : std::runtime_error(what), kind_(kind) {}
  ErrorKind kind() const { return kind_; }

 private:
  ErrorKind kind_;
};

enum class SessionStatus { kRunning, kFinished, kFailed, kInterrupted };
std::string ToString(SessionStatus status);
bool FromString(const std::string& text, SessionStatus* status);

enum class FrameStatus { kFinished, kPartial };
std::string ToString(FrameStatus status);
bool FromString(const std::string& text, FrameStatus* status);

/// Parameter values in a meaningful order (sigma1, sigma2, L, Ltilde for the
/// antenna).
using NamedValues = std::vector<std::pair<std::string, double>>;
/// Metric values; absent (null) when a run diverged or a metric does not exist.
using NamedOptionals =
    std::vector<std::pair<std::string, std::optional<double>>>;
/// The value of `name` in `values` (absent: none, or the name is not there).
inline std::optional<double> ValueOf(const NamedOptionals& values,
                                     const std::string& name) {
  for (const auto& [k, x] : values)
    if (k == name) return x;
  return std::nullopt;
}

struct RegionRecord {
  int64_t id = 0;
  std::string name;
  std::string plant;           // plant variant, e.g. "antenna"
  std::string disturbance;     // disturbance type, e.g. "none"
  std::string reference_json;  // the reference model as a JSON object
  std::string description;
  std::string definition;  // the whole region file (TOML), enough to rebuild
                           // every experiment
  std::string created;     // UTC, ISO 8601
};

struct SessionRecord {
  int64_t id = 0;
  int64_t region_id = 0;
  std::string region;   // region name
  std::string learner;  // "hooke-jeeves", "simulate", "secant-ilc", "mnmv", ...
  std::string options_json;  // the learner's options as a JSON object
  SessionStatus status = SessionStatus::kRunning;
  std::string message;
  std::string started, finished;  // finished empty while running
  int64_t trials = 0;             // number of trials journaled
  std::string owner;  // the process that began or last resumed it, as
                      // HOST:PID
};

struct TrialRecord {
  int64_t id = 0;
  int64_t session_id = 0;
  int64_t seq = 0;  // 1, 2, ... within the session
  NamedValues params;
  NamedOptionals metrics;
  std::optional<double>
      objective;  // PI (or the learner's objective); absent when the run failed
  std::string status =
      "ok";  // "ok", "diverged", "solver_failed", "failed", ...
  std::string message;
  std::string started;
  double wall_seconds = 0.0;
  std::string detail_json;  // learner-specific JSON object, may be empty
};

/// One cell of a sensitivity table: how strongly `metric` moves with
/// `parameter`.
struct SensitivityEntry {
  std::string parameter;
  std::string metric;
  double magnitude =
      0.0;  // mean of |normalised change|, >= 0 (Gao et al. Table 2)
  double signed_mean = 0.0;  // mean of the signed normalised change: the
                             // direction that lowers the metric
  int64_t samples = 0;       // steps averaged
};

struct FrameRecord {
  int64_t id = 0;
  int64_t region_id = 0;
  std::string region;
  std::optional<int64_t>
      session_id;  // the session that learned it (absent when imported)
  std::string learner;
  FrameStatus status = FrameStatus::kFinished;
  std::string created;
  int64_t evaluations = 0;
  NamedValues initial_params;
  NamedOptionals initial_metrics;
  NamedValues optimal_params;  // S_opt
  NamedOptionals optimal_metrics;
  std::vector<SensitivityEntry> sensitivity;
  std::string rules;        // generated online tuning rules (CLIPS text)
  std::string ilc_json;     // secant ILC result (learned input history, learned
                            // P), may be empty
  std::string bounds_json;  // uncertainty bounds per frequency, may be empty
  std::string origin;       // where an imported frame came from
};

struct OpenOptions {
  bool read_only = false;  // queries: never creates, never writes
  // A writer that continues what is there (a resume, a store into a learned
  // region): a missing file is bad input, never created. (A server's
  // database is made by its administrator, never by adaptune.)
  bool existing = false;
  int busy_timeout_ms =
      5000;  // how long a writer waits for another writer's lock
};

/// Counts of what an import added.
struct ImportSummary {
  int regions_added = 0, regions_matched = 0, frames_added = 0;
  int frames_present = 0;  // already in the knowledge base: not added again
  std::vector<int64_t> frame_ids;  // the new ids of the imported frames
};

class KnowledgeBase {
 public:
  static constexpr int kSchemaVersion = 1;

  /// Opens (a writer creates the file and its schema when absent). Throws
  /// DatabaseError: kBadInput for a missing file (read-only), a directory, a
  /// file that is not an adaptune database, a corrupt one, a read-only one
  /// opened for writing, or one from a newer schema; never rewrites such a
  /// file. A `path` that IsServerAddress names a PostgreSQL database instead
  /// (the schema in the connection's current schema, made there by the first
  /// writer): kBadInput for an address libpq cannot parse or a schema that
  /// holds other tables, kFailure when the server cannot be reached.
  static KnowledgeBase Open(const std::string& path,
                            const OpenOptions& options = {});
  ~KnowledgeBase();
  KnowledgeBase(KnowledgeBase&&) noexcept;
  KnowledgeBase& operator=(KnowledgeBase&&) noexcept;

  const std::string& path() const;
  int schema_version() const;
  /// Result of PRAGMA integrity_check ("ok" when sound).
  std::string IntegrityCheck() const;

  // Regions. EnsureRegion inserts a new name, returns the id of an identical
  // one, and throws kBadInput when the name is taken by a different definition.
  int64_t EnsureRegion(const RegionRecord& region);
  std::optional<RegionRecord> FindRegion(const std::string& name) const;
  std::vector<RegionRecord> ListRegions() const;

  // Sessions. A session that says "running" but whose process is gone reads as
  // interrupted.
  int64_t BeginSession(int64_t region_id,
                       const std::string& learner,
                       const std::string& options_json);
  void EndSession(int64_t session_id,
                  SessionStatus status,
                  const std::string& message);
  /// Takes over an interrupted or failed session (with `reopen_finished`, a
  /// finished one too, to continue it): it is running again, owned by this
  /// process, and `options_json` (when not empty) replaces its stored options.
  /// Throws kBadInput for a session that is unknown, finished (unless
  /// reopened), or still running in a live process.
  void ResumeSession(int64_t session_id,
                     const std::string& options_json = "",
                     bool reopen_finished = false);
  /// Stores the session's frame and ends the session finished with `message`,
  /// in one transaction; a frame the session stored before (a continued
  /// session's partial one) is replaced. Returns the new frame's id.
  int64_t FinishSession(int64_t session_id,
                        const FrameRecord& frame,
                        const std::string& message);
  std::optional<SessionRecord> GetSession(int64_t session_id) const;
  /// One trivial query: throws DatabaseError when the knowledge base cannot
  /// be reached (a PostgreSQL server gone away); does nothing otherwise.
  void CheckReachable() const;
  std::vector<SessionRecord> ListSessions() const;

  /// Journals one trial in its own transaction (or in the open batch). Returns
  /// its id.
  int64_t AddTrial(const TrialRecord& trial);
  std::vector<TrialRecord> ListTrials(int64_t session_id) const;

  /// Stores a frame and its sensitivity table in one transaction.
  int64_t AddFrame(const FrameRecord& frame);
  std::optional<FrameRecord> GetFrame(int64_t frame_id) const;
  std::vector<FrameRecord> ListFrames(
      const std::optional<std::string>& region = std::nullopt) const;
  /// The newest finished frame of a region (of one learner, when given).
  std::optional<FrameRecord> CurrentFrame(
      const std::string& region,
      const std::optional<std::string>& learner = std::nullopt) const;

  /// A claim on a piece of shared work (a campaign's region, by name) that
  /// every process using this PostgreSQL knowledge base respects, wherever it
  /// runs: false when another process holds it. Held until ReleaseClaim or
  /// until this connection ends (a killed process loses it at once). Throws
  /// kBadInput on SQLite, whose processes share out work on one machine
  /// instead (campaign --jobs).
  bool TryClaim(const std::string& name);
  void ReleaseClaim(const std::string& name);

  /// Groups writes in one transaction (BEGIN IMMEDIATE): faster, but a kill
  /// loses the whole batch.
  class Batch {
   public:
    ~Batch();
    Batch(Batch&&) noexcept;
    Batch(const Batch&) = delete;
    Batch& operator=(const Batch&) = delete;
    Batch& operator=(Batch&&) = delete;
    void Commit();

   private:
    friend class KnowledgeBase;
    explicit Batch(KnowledgeBase* kb);
    KnowledgeBase* kb_;
    bool open_ = true;
  };
  Batch BeginBatch();

  /// JSON of regions and their frames (all, or one region's, or one frame with
  /// its region).
  std::string ExportJson(
      const std::optional<std::string>& region = std::nullopt,
      const std::optional<int64_t>& frame = std::nullopt) const;
  /// Imports an export document in one transaction; anything malformed or
  /// inconsistent rejects it whole with kBadInput naming `source` and the JSON
  /// path. A frame already present (same region and content) is skipped, so
  /// importing a file twice adds nothing the second time.
  ImportSummary ImportJson(const std::string& text, const std::string& source);

 private:
  struct Impl;
  explicit KnowledgeBase(std::unique_ptr<Impl> impl);
  static KnowledgeBase OpenServer(const std::string& address,
                                  const OpenOptions& options);
  std::unique_ptr<Impl> impl_;
};

/// True when `path` is a PostgreSQL address rather than a file: a
/// postgresql:// or postgres:// URI, or a libpq keyword=value string
/// ("host=db1 dbname=adaptune").
bool IsServerAddress(const std::string& path);

/// True when two region definitions (TOML) have the same keys and values;
/// comments and blank lines do not count.
bool SameDefinition(const std::string& a, const std::string& b);
/// The first key whose value differs between a stored definition and a given
/// one, for people: "key 'simulation.method' is "cvode" here, "auto" in the
/// knowledge base".
std::string DefinitionDifference(const std::string& stored,
                                 const std::string& given);

/// The current UTC time as ISO 8601 with milliseconds, e.g.
/// 2026-12-12T07:49:07.123Z.
std::string NowUtc();

}  // namespace adaptune::database
