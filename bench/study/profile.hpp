#pragma once
// Study profiles: a study is data. A profile (YAML, format in profiles/STUDIES.md; built-in ones in
// profiles/studies/*.yaml, embedded in the binary) names scenarios, missions, kidnap settings,
// planner configurations, seeds, threads per trial and limits; Expand() turns it into the list of
// trial specifications, each run by the same RunEpisode() that `m3p run` uses.
//
// Trial order (and so shards and progress) is seed-major: for each seed, every scenario x kidnap x
// mission x planner x threads, so a study stopped half-way holds complete planner pairs.
// A trial's key names it for resume, shards and merge:
//   scenario|mission|kidnap|planner@<config fingerprint>|seed|t<threads>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "m3p/sim/episode.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p::study {

struct PlannerEntry {
  std::string name;                                            ///< the name the study reports it under
  std::string preset;                                          ///< the preset it starts from (sim/params.hpp)
  std::vector<std::pair<std::string, std::string>> overrides;  ///< profile `set` then the entry's own
  PlannerConfig config;
  std::string fingerprint;  ///< ConfigFingerprint(config)
};

struct ScenarioEntry {
  std::string name;   ///< as the profile names it (label in the database)
  std::string where;  ///< what LoadScenario() is given (a path resolved against the profile's folder)
  /// The scenario's own kidnap settings (`{name: rooms:8, kidnaps: [paper]}`) instead of the profile's.
  std::optional<std::vector<KidnapSpec>> kidnaps;
};

struct StudyLimits {
  std::optional<int> recovery_steps;  ///< sets execution.max_steps
  std::optional<int> mission_steps;   ///< sets mission.max_steps
  double trial_timeout_s = 600.0;     ///< wall-clock safety net per trial (the trial becomes a `timeout` row)
  /// The trial process's address space (setrlimit RLIMIT_AS), MiB; past it the trial becomes a
  /// `memory` row. Unset: no limit.
  std::optional<int> trial_memory_mb;
};

struct StudyProfile {
  std::string name;
  std::string description;
  std::string source;  ///< file path or "builtin:<name>"
  std::string text;    ///< the profile as written (stored in the database)
  std::vector<ScenarioEntry> scenarios;
  std::vector<MissionKind> missions;
  std::vector<KidnapSpec> kidnaps;
  std::vector<PlannerEntry> planners;
  std::vector<std::uint64_t> seeds;
  std::vector<int> threads;  ///< threads per trial
  StudyLimits limits;
  bool pictures = true;  ///< store one representative episode picture per planner
  bool trace = false;    ///< store each trial's task trace and its phases (`m3p study --trace` too)
};

struct TrialSpec {
  int index = 0;  ///< position in the expanded list
  std::string key;
  int scenario = 0;  ///< index into profile.scenarios
  MissionKind mission = MissionKind::kRecover;
  KidnapSpec kidnap;
  int planner = 0;  ///< index into profile.planners
  std::uint64_t seed = 0;
  int threads = 1;
};

/// The built-in study names (`m3p studies`).
std::vector<std::string> BuiltinStudyNames();
/// The built-in profile's description line (empty if none).
std::string BuiltinStudyDescription(const std::string& name);

/// Parses a profile; `source` names it in errors, `base_dir` resolves relative scenario paths.
/// Checks every name before any trial runs: planners and their parameters (sim/params.hpp),
/// missions, kidnaps, and that every scenario loads. Throws InputError(source, field, expected).
StudyProfile ParseStudyProfile(const std::string& text, const std::string& source, const std::string& base_dir);
/// A built-in name (`m3p studies`) or a YAML file path.
StudyProfile LoadStudyProfile(const std::string& name_or_path);

/// Replaces the seeds with n seeds from the profile's first one on (`--trials N`).
void SetTrialCount(StudyProfile* profile, int n);

/// Every trial of the profile, in order.
std::vector<TrialSpec> ExpandTrials(const StudyProfile& profile);

/// Shard `index` of `count`: the trials whose index is congruent to `index` modulo `count`.
std::vector<TrialSpec> ShardOf(const std::vector<TrialSpec>& trials, int index, int count);

/// A stable 64-bit hash of the profile text, as 16 hex digits (the study's identity for --resume).
std::string ProfileHash(const std::string& text);

}  // namespace m3p::study
