#pragma once
// Export of a results database in OMPL's benchmark log format, so that OMPL's own
// `ompl_benchmark_statistics` (Debian package ompl-demos) loads it into its database and Planner
// Arena can show it.
//
// One experiment per (scenario, mission, kidnap setting, threads), with those as experiment
// properties (Planner Arena makes them selectors); one "planner" per configuration; one run per
// seed with the per-run properties
//   time REAL (planning compute [s]), solved BOOLEAN (= success: localized to the true pose, and for
//   the full mission the goal reached), memory REAL (peak MB), seed INTEGER, steps INTEGER,
//   recovery_steps INTEGER, distance REAL [m], replans INTEGER, initial_modes INTEGER,
//   localized BOOLEAN, wrong_localization BOOLEAN, collided BOOLEAN, status VARCHAR, termination VARCHAR,
//   belief_generation_time REAL, target_time REAL, candidate_time REAL, rollout_time REAL, wall_time REAL
// and the progress properties "time REAL" (the recovery's step, as OMPL requires a first column
// named time) and "modes INTEGER": the mode count at every change.

#include <string>
#include <vector>

namespace m3p::store {

/// OMPL's importer reads one experiment per log file: with a single experiment the log is
/// `log_path` itself, with several each goes to `log_path` with ".<experiment>" inserted before the
/// extension (results.log -> results.six_corridor-recover-paper-t1.log). Returns the files written.
/// Throws SqliteError / std::runtime_error.
std::vector<std::string> ExportOmplLog(const std::string& db_path, const std::string& log_path);

}  // namespace m3p::store
