#pragma once
// The results database of studies (SQLite; schema documented in profiles/STUDIES.md).
//
//   meta            key/value: schema_version
//   studies         one row per invocation of `m3p study` (a whole run, a shard, a resume): the
//                   profile text and hash, git commit and dirty flag, host, CPU model, cores, compiler,
//                   build type, how trials were run (jobs, threads), start and end time, the trials'
//                   elapsed wall time (throughput), Slurm ids
//   configurations  one row per planner configuration (name + fingerprint): preset, overrides, and
//                   every parameter value (config_params)
//   trials          one row per trial: its key, scenario, mission, kidnap, configuration, seed, threads,
//                   status (ok, error, crash, timeout, memory, interrupted) and every field of the episode record as typed
//                   columns (plus the whole record as JSON), with how it ran (host, jobs, concurrent
//                   trials, peak memory)
//   replans         one row per replan of a trial
//   mode_counts     the mode-count time series of a trial's recovery as change points (step, modes)
//   pictures        representative episode pictures (PNG) per scenario and planner
//   trial_phases    per trial run with `m3p study --trace`: per phase of its task trace, the instances,
//                   tasks, work, span and wall time (study/trace_profile.hpp)
//   trial_traces    per trial run with `m3p study --trace`: its whole task trace (Chrome trace-event
//                   JSON, zlib-compressed; `m3p export --traces DIR` writes them out)
//
// Every finished trial is written in one transaction (WAL journal), so `kill -9` at any moment
// loses at most the trials in flight and leaves a valid database.

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <variant>
#include <vector>

#include "store/sqlite.hpp"

namespace m3p::store {

/// Version 2 (issue 7) added the belief's update cost, the particle belief's counts and the shadow
/// particle filter's columns to `trials`; version 3 (issue 22) the `trial_columns` table (every column's
/// type, unit and doc, from store/trial_columns.hpp) and the columns declared since; version 4 (issue 21)
/// the optimal bound's columns (oracle_*, competitive_ratio*); version 5 (issue 18) the trial_phases and
/// trial_traces tables and studies.trials_elapsed_s. Older databases stay readable and mergeable.
inline constexpr int kSchemaVersion = 5;

using Blob = std::vector<unsigned char>;
using Value = std::variant<std::monostate, std::int64_t, double, std::string, Blob>;
using Row = std::vector<std::pair<std::string, Value>>;

struct StudyRunInfo {
  std::string name;
  std::string profile_source;
  std::string profile_text;
  std::string profile_hash;
  std::string git_commit;
  bool git_dirty = false;
  std::string m3p_version;
  std::string host;
  std::string cpu_model;
  int cores = 0;
  std::string compiler;
  std::string build_type;
  std::string command;  ///< the command line
  int jobs = 1;         ///< trials at once
  std::string shard;    ///< "I/N" or ""
  int trials_planned = 0;
  std::string started_at;  ///< ISO 8601 UTC
  std::string slurm_job_id, slurm_array_job_id, slurm_array_task_id;
};

struct ConfigurationInfo {
  std::string name;
  std::string preset;
  std::string fingerprint;
  std::string overrides_json;                               ///< [[name, value], ...]
  std::vector<std::pair<std::string, std::string>> params;  ///< every parameter's value
};

/// One finished trial as the runner hands it over: the trial's identity, how it ran, and the
/// episode record (JSON text, empty unless status == "ok").
/// One phase of a trial's task trace (study/trace_profile.hpp's PhaseSummary).
struct TrialPhase {
  std::string name;
  int instances = 0;
  int tasks = 0;
  double work_s = 0.0, span_s = 0.0, wall_s = 0.0;
};

struct TrialResult {
  std::string key;
  int trial_index = 0;
  std::string scenario;
  std::string mission;
  std::string kidnap;  ///< the kidnap setting's label ("paper", "random", "pose(...)")
  double kidnap_x = 0, kidnap_y = 0, kidnap_theta = 0;
  std::string planner;  ///< configuration name
  std::int64_t configuration_id = 0;
  std::uint64_t seed = 0;
  int threads = 1;
  std::string status = "ok";  ///< ok, error, crash, timeout, memory, interrupted
  std::string error;
  std::string record_json;
  double wall_s = 0.0;  ///< the child process, end to end
  std::int64_t peak_rss_kb = 0;
  double cpu_user_s = 0.0, cpu_sys_s = 0.0;
  std::string host;
  int jobs = 1;
  int concurrent_max = 1;  ///< most trials running at once while this one ran
  std::string started_at, finished_at;
  std::string slurm_job_id, slurm_array_task_id;
  /// With `m3p study --trace`: the trial's task trace (Chrome trace-event JSON) and its phases.
  std::string trace_json;
  int trace_events = 0;
  std::vector<TrialPhase> phases;
};

class ResultsDb {
 public:
  /// kUpgrade: a database of an older schema version is upgraded in place when opened (the new
  /// columns added and filled from each trial's record_json), so trials can be added to it.
  /// kAsIs: it is left as it is (merge's inputs); schema_version() says what it holds.
  enum class Open { kUpgrade, kAsIs };
  /// Opens `path`, creating it and its schema when `create` (an empty file too); checks the schema
  /// version (1 to kSchemaVersion are read) and the tables. Throws NotAResultsDatabase for an SQLite
  /// file that is not one (an empty file opened without `create` included), SqliteError for one that
  /// is not SQLite's or is damaged (DescribeFileProblem() says which).
  ResultsDb(const std::string& path, bool create, Open mode = Open::kUpgrade);

  int schema_version() const { return schema_version_; }
  /// SQLite's quick_check of the whole file; throws SqliteError (SQLITE_CORRUPT) naming the first
  /// problem. Merge's inputs, export and a resumed study are checked before anything is written.
  void CheckIntegrity();
  /// Every row's references (trials to studies and configurations, replans and mode counts to
  /// trials) are there; throws NotAResultsDatabase naming the tables otherwise. A resumed study adds
  /// to a database only when they are.
  void CheckReferences();

  Database& db() { return db_; }

  std::int64_t BeginStudy(const StudyRunInfo& info);
  /// `trials_elapsed_s`: the wall time from the first trial's start to the last one's end (the
  /// study's throughput is trials_run / trials_elapsed_s; version 5).
  void FinishStudy(std::int64_t study_id, const std::string& finished_at, int trials_run, double trials_elapsed_s);
  /// The id of the configuration (name, fingerprint), inserting it when new.
  std::int64_t EnsureConfiguration(const ConfigurationInfo& info);
  /// Keys of the trials stored for (profile hash, git commit): what --resume skips.
  std::set<std::string> StoredTrialKeys(const std::string& profile_hash, const std::string& git_commit);
  /// Inserts the trial with its replans and mode counts, in one transaction.
  void InsertTrial(std::int64_t study_id, const TrialResult& trial);
  void InsertPicture(std::int64_t study_id, const std::string& trial_key, const std::string& scenario,
                     const std::string& mission, const std::string& kidnap, const std::string& planner,
                     const std::string& caption, const std::vector<unsigned char>& png);
  /// Trial count by study.
  int CountTrials();
  /// The stored task traces: (trial key, trial id, Chrome trace-event JSON), in trial order.
  std::vector<std::tuple<std::string, std::int64_t, std::string>> Traces();

  /// Joins the databases `inputs` into `out` (created if missing): studies, configurations (shared
  /// ones once), trials with their replans and mode counts, pictures. A trial already present for
  /// the same profile hash and commit is not copied twice. An older input is read as it is (not
  /// upgraded): its trials get the newer columns from their record_json; an older `out` is upgraded.
  /// Every input is opened and checked (CheckIntegrity) before `out` is opened, so a damaged input
  /// leaves `out` as it was (and creates no new one). Interrupted placeholders are not copied.
  static void Merge(const std::string& out, const std::vector<std::string>& inputs);

 private:
  void CreateSchema();
  void Upgrade();
  void ApplyFaultInjection();
  std::int64_t InsertRow(const std::string& table, const Row& row);
  Database db_;
  int schema_version_ = kSchemaVersion;
};

/// The columns of the trials table that are measurements of time or of the machine (they differ
/// between two runs of the same trial); everything else is a function of the trial's key.
const std::set<std::string>& NonDeterministicTrialColumns();

/// The columns of `trials` added after schema version `version`, in their order.
std::vector<std::string> TrialColumnsAddedAfter(int version);

/// "2026-12-15T02:24:21Z"
std::string UtcNow();

}  // namespace m3p::store
