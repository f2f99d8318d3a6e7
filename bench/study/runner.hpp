#pragma once
// Runs the trials of a study into a results database.
//
// Each trial runs in a child process (fork): a crash inside a planner, an exception or a timeout is a
// row with its reason, never the end of the study; the child's peak memory and CPU time come from
// wait4(); `--jobs N` runs N children at once. A trial's result is a function of its specification
// alone (the child builds its world and executor from it), so it does not depend on N. The parent
// is the only writer of the database and commits each finished trial in its own transaction.
//
// The parent stays single-threaded (no TBB before fork); children exit with _exit().
//
// Faults: a trial past its memory limit (RLIMIT_AS in the child) is a `memory` row. SIGINT or
// SIGTERM stops the study: the trials in flight are killed and stored as `interrupted` rows (no
// record), which --resume re-runs and replaces. A full disk (SQLITE_FULL on a trial's transaction)
// stops the study with the trials committed before intact (RunSummary::disk_full).

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "m3p/scenario/scenario.hpp"
#include "study/profile.hpp"

namespace m3p::study {

struct RunnerOptions {
  std::string db_path;
  int jobs = 1;                              ///< trials at once
  std::optional<int> threads;                ///< overrides the profile's threads per trial
  bool resume = false;                       ///< skip the trials stored for the same profile and commit
  std::optional<std::pair<int, int>> shard;  ///< (index, count)
  bool pictures = true;                      ///< store representative episode pictures (profile.pictures too)
  bool progress_tty = false;                 ///< a one-line progress bar instead of a line per trial
  bool quiet = false;
  std::string command_line;            ///< stored in the studies table
  std::optional<int> trial_memory_mb;  ///< overrides the profile's limits.trial_memory_mb
  bool trace = false;                  ///< trace every trial (as the profile's `trace: true`)
};

struct RunSummary {
  int planned = 0;  ///< trials in this run (after shard)
  int skipped = 0;  ///< already stored (resume)
  int run = 0;
  int failed = 0;  ///< status != ok
  bool interrupted = false;
  int signal = 0;            ///< the signal that interrupted the study (SIGINT, SIGTERM)
  int interrupted_rows = 0;  ///< trials in flight when it was interrupted, stored as `interrupted`
  bool disk_full = false;    ///< a trial could not be stored (SQLITE_FULL); the study stopped
  std::string disk_error;    ///< SQLite's message then
  int lost_in_flight = 0;    ///< trials running (or finished but not stored) when the disk filled
  std::int64_t study_id = 0;
  double trials_elapsed_s = 0.0;  ///< from the first trial's start to the last one's end
};

/// Loads every scenario of the profile (once, in the parent).
std::vector<Scenario> LoadStudyScenarios(const StudyProfile& profile);

/// Runs the study. Progress goes to `out`; throws InputError for unusable options.
RunSummary RunStudy(const StudyProfile& profile, const std::vector<Scenario>& scenarios, const RunnerOptions& options,
                    std::ostream& out);

/// Runs one trial in this process and returns its record as JSON (the child's work; also used by
/// tests). The kidnap pose actually used is stored in *kidnap_pose. With `traced`, the trial runs
/// under a task trace (common/trace.hpp), and the payload carries it ("trace": Chrome trace-event
/// JSON, "trace_events") and its phases ("phases": study/trace_profile.hpp's summaries); the record
/// is the same (tracing changes no result).
std::string RunTrialInProcess(const StudyProfile& profile, const std::vector<Scenario>& scenarios,
                              const TrialSpec& trial, Pose* kidnap_pose, const std::string& render_dir = {},
                              bool traced = false);

/// The per-scenario/planner summary table of everything the database holds for this profile and
/// commit (the end of `m3p study`).
std::string SummaryTable(const std::string& db_path, const std::string& profile_hash, const std::string& commit);

}  // namespace m3p::study
