#include "store/trial_columns.hpp"

#include <algorithm>
#include <sstream>

namespace m3p::store {

namespace {

using Json = nlohmann::json;

Value J(const Json& j, const char* key) { return JsonValue(j, key); }

}  // namespace

Value JsonValue(const Json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || j[key].is_null()) return std::monostate{};
  const Json& v = j[key];
  if (v.is_boolean()) return static_cast<std::int64_t>(v.get<bool>() ? 1 : 0);
  if (v.is_number_integer() || v.is_number_unsigned()) return v.get<std::int64_t>();
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

namespace {

bool Truthy(const Json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_boolean() && j[key].get<bool>();
}

Value Bool(bool b) { return static_cast<std::int64_t>(b ? 1 : 0); }
Value Text(const std::string& s) { return s.empty() ? Value{} : Value{s}; }

const Json& Rec(const TrialView& v) { return *v.recovery; }
const Json& Top(const TrialView& v) { return *v.record; }
// The full mission's member (NULL for a recovery).
Value FullJ(const TrialView& v, const char* key) { return v.full ? J(Top(v), key) : Value{}; }

// Summaries of a count series: mean, most, last (NULL when empty).
Value SeriesMean(const Json& s) {
  if (!s.is_array() || s.empty()) return std::monostate{};
  double sum = 0;
  for (const Json& n : s) sum += n.get<double>();
  return sum / static_cast<double>(s.size());
}
Value SeriesMax(const Json& s) {
  if (!s.is_array() || s.empty()) return std::monostate{};
  std::int64_t mx = 0;
  for (const Json& n : s) mx = std::max<std::int64_t>(mx, n.get<std::int64_t>());
  return mx;
}
Value SeriesLast(const Json& s) {
  if (!s.is_array() || s.empty()) return std::monostate{};
  return s.back().get<std::int64_t>();
}
const Json& Member(const Json& j, const char* key) {
  static const Json null;
  return j.is_object() && j.contains(key) ? j[key] : null;
}

double ReplanSum(const TrialView& v, const char* key) {
  double sum = 0.0;
  for (const Json& p : Member(Rec(v), "replans")) sum += p.value(key, 0.0);
  return sum;
}

// The shadow filter's record (null when it did not run).
const Json* Shadow(const TrialView& v) {
  const Json& s = Member(Rec(v), "shadow_pf");
  return s.is_object() ? &s : nullptr;
}
Value ShadowJ(const TrialView& v, const char* key) {
  const Json* s = Shadow(v);
  return s ? J(*s, key) : Value{};
}

bool Correct(const TrialView& v) { return Truthy(Rec(v), "correct"); }

#define TRIAL(name, type, unit, det, doc, expr) \
  {name, type, unit, doc, det, 1, false, [](const TrialView& v) -> Value { return expr; }}
#define RECORD(name, type, unit, det, since, doc, expr) \
  {name, type, unit, doc, det, since, true, [](const TrialView& v) -> Value { return expr; }}

const std::vector<TrialColumn> kColumns = {
    // --- The trial's identity (the runner's) ---
    TRIAL("trial_key", "TEXT", "", true, "the trial's key (scenario, mission, kidnap, configuration, seed, threads)",
          v.trial->key),
    TRIAL("trial_index", "INTEGER", "", true, "its index in the profile's expansion",
          static_cast<std::int64_t>(v.trial->trial_index)),
    TRIAL("scenario", "TEXT", "", true, "as the profile names it", v.trial->scenario),
    TRIAL("mission", "TEXT", "", true, "recover or full", v.trial->mission),
    TRIAL("kidnap", "TEXT", "", true, "the kidnap setting: paper, random, random_seeing, pose(x,y,theta)",
          v.trial->kidnap),
    TRIAL("kidnap_x", "REAL", "m", true, "the kidnap pose actually used", v.trial->kidnap_x),
    TRIAL("kidnap_y", "REAL", "m", true, "", v.trial->kidnap_y),
    TRIAL("kidnap_theta", "REAL", "rad", true, "", v.trial->kidnap_theta),
    TRIAL("planner", "TEXT", "", true, "the configuration's name (configuration_id: its row)", v.trial->planner),
    TRIAL("seed", "INTEGER", "", true, "the run seed", static_cast<std::int64_t>(v.trial->seed)),
    TRIAL("threads", "INTEGER", "", true, "threads inside the trial", static_cast<std::int64_t>(v.trial->threads)),
    TRIAL("status", "TEXT", "", true,
          "ok, error (an exception: its message), crash (a signal or no result: stderr's tail), timeout, memory "
          "(past the trial memory limit), interrupted (running when the study was stopped; --resume re-runs it)",
          v.trial->status),
    TRIAL("error", "TEXT", "", true, "what went wrong, for a trial that is not ok", Text(v.trial->error)),
    // --- Outcome ---
    RECORD("success", "INTEGER", "", true, 1,
           "recover: correct; full: the goal reached after a correct recovery, no collision",
           Bool(v.full ? Truthy(Top(v), "reached_goal") && Correct(v) && !Truthy(Top(v), "collided") : Correct(v))),
    RECORD("localized", "INTEGER", "", true, 1, "the recovery left one mode (converged, for particles)",
           Bool(Truthy(Rec(v), "localized"))),
    RECORD("correct", "INTEGER", "", true, 1, "... within the correctness tolerances of the true pose (0.5 m, 0.3 rad)",
           Bool(Correct(v))),
    RECORD("wrong_localization", "INTEGER", "", true, 1, "localized far from the true pose: the worst failure",
           Bool(Rec(v).contains("wrong_localization") ? Truthy(Rec(v), "wrong_localization")
                                                      : Truthy(Rec(v), "localized") && !Correct(v))),
    RECORD("collided", "INTEGER", "", true, 1, "the true robot hit an obstacle", Bool(Truthy(Top(v), "collided"))),
    RECORD("termination", "TEXT", "", true, 1, "the episode's ending (README, JSON output)", J(Top(v), "termination")),
    RECORD("recovery_termination", "TEXT", "", true, 1, "the recovery's ending", J(Rec(v), "termination")),
    RECORD("steps", "INTEGER", "steps", true, 1, "executed steps of the episode", J(Top(v), "steps")),
    RECORD("recovery_steps", "INTEGER", "steps", true, 1, "executed steps of its recovery", J(Rec(v), "steps")),
    RECORD("distance_m", "REAL", "m", true, 1, "path length of the true robot (the kidnapping's jump excluded)",
           J(Top(v), "distance_m")),
    RECORD("recovery_distance_m", "REAL", "m", true, 1, "... during the recovery", J(Rec(v), "distance_m")),
    RECORD("replans", "INTEGER", "", true, 1, "planning decisions of the recovery",
           static_cast<std::int64_t>(Member(Rec(v), "replans").size())),
    RECORD("initial_samples", "INTEGER", "", true, 1,
           "Algorithm 1's valid lattice samples (particles: the global initialisation's count)",
           J(Member(Rec(v), "initial_belief"), "samples")),
    RECORD("prefilter_survivors", "INTEGER", "", true, 1, "samples that entered Algorithm 1's first full update",
           J(Member(Rec(v), "initial_belief"), "prefilter_survivors")),
    RECORD("initial_modes", "INTEGER", "", true, 1, "modes of the generated belief",
           J(Member(Rec(v), "initial_belief"), "modes")),
    RECORD("max_modes", "INTEGER", "", true, 1, "most modes during the recovery", SeriesMax(Member(Rec(v), "mode_history"))),
    RECORD("final_modes", "INTEGER", "", true, 1, "modes at its end", SeriesLast(Member(Rec(v), "mode_history"))),
    RECORD("final_error_m", "REAL", "m", true, 1, "the final estimate (heaviest mode) against the truth",
           J(Rec(v), "final_error_m")),
    RECORD("final_error_rad", "REAL", "rad", true, 1, "", J(Rec(v), "final_error_rad")),
    // --- Compute ---
    RECORD("belief_generation_s", "REAL", "s", false, 1, "Algorithm 1 (particles: initialisation and standing updates)",
           J(Rec(v), "belief_generation_s")),
    RECORD("targets_s", "REAL", "s", false, 1, "target selection, summed over the replans", ReplanSum(v, "targets_s")),
    RECORD("candidates_s", "REAL", "s", false, 1, "candidate generation (RRT*, post-processing, controls), summed",
           ReplanSum(v, "candidates_s")),
    RECORD("rollouts_s", "REAL", "s", false, 1, "rollouts (and exploration scoring), summed", ReplanSum(v, "rollouts_s")),
    RECORD("replan_compute_s", "REAL", "s", false, 1, "every replan's wall time, summed", ReplanSum(v, "compute_s")),
    RECORD("planning_compute_s", "REAL", "s", false, 1, "belief generation + every replan",
           J(Rec(v), "planning_compute_s")),
    RECORD("episode_wall_s", "REAL", "s", false, 1, "the episode, simulation included", J(Top(v), "wall_s")),
    // --- The full mission (NULL for recover) ---
    RECORD("reached_goal", "INTEGER", "", true, 1, "the belief ended in the goal node's funnel and the true robot within mission.goal_tolerance_m of the goal", FullJ(v, "reached_goal")),
    RECORD("goal_error_m", "REAL", "m", true, 1, "the true robot's distance to the goal at the end",
           FullJ(v, "goal_error_m")),
    RECORD("kidnapped_at_step", "INTEGER", "steps", true, 1, "", FullJ(v, "kidnapped_at_step")),
    RECORD("lost_detected_at_step", "INTEGER", "steps", true, 1, "", FullJ(v, "lost_detected_at_step")),
    RECORD("detection_delay_steps", "INTEGER", "steps", true, 1, "", FullJ(v, "detection_delay_steps")),
    RECORD("roadmap_nodes", "INTEGER", "", true, 1, "FIRM roadmap nodes",
           v.full ? J(Member(Top(v), "roadmap"), "nodes") : Value{}),
    RECORD("roadmap_edges", "INTEGER", "", true, 1, "FIRM roadmap edges",
           v.full ? J(Member(Top(v), "roadmap"), "edges") : Value{}),
    RECORD("roadmap_mean_edge_success", "REAL", "", true, 4, "FIRM edges' Monte Carlo success fractions, mean",
           v.full ? J(Member(Top(v), "roadmap"), "mean_edge_success") : Value{}),
    RECORD("roadmap_build_s", "REAL", "s", false, 1, "", FullJ(v, "roadmap_build_s")),
    RECORD("policy_solve_s", "REAL", "s", false, 1, "dynamic programming, all solves", FullJ(v, "policy_solve_s")),
    RECORD("rejoin_s", "REAL", "s", false, 1, "the localized belief joining the roadmap", FullJ(v, "rejoin_s")),
    // --- Path post-processing ---
    RECORD("refinements", "INTEGER", "", true, 1, "candidates an optimiser (Ceres) refined", J(Rec(v), "refinements")),
    RECORD("refinements_rejected", "INTEGER", "", true, 1, "... whose refinement failed the validity check",
           J(Rec(v), "refinements_rejected")),
    RECORD("tracking_fallbacks", "INTEGER", "", true, 1, "tracked trajectories that fell back to turn-and-drive",
           J(Rec(v), "tracking_fallbacks")),
    RECORD("refine_s", "REAL", "s", false, 1, "refinement compute", J(Rec(v), "refine_s")),
    // --- Version 2 (issue 7): the belief's cost, particle counts, the shadow particle filter ---
    RECORD("belief", "TEXT", "", true, 2, "the planner's belief: gmm (the mixture) or particles",
           Rec(v).contains("belief") ? J(Rec(v), "belief") : Value{std::string("gmm")}),
    RECORD("belief_update_s", "REAL", "s", false, 2, "the belief's motion + measurement updates (executed steps)",
           J(Rec(v), "belief_update_s")),
    RECORD("belief_update_per_step_s", "REAL", "s", false, 2, "... per executed step",
           J(Rec(v), "belief_update_per_step_s")),
    RECORD("particles_mean", "REAL", "", true, 2,
           "belief particles: the count after each step (index 0: after the standing updates), mean",
           SeriesMean(Member(Rec(v), "particle_history"))),
    RECORD("particles_max", "INTEGER", "", true, 2, "... most", SeriesMax(Member(Rec(v), "particle_history"))),
    RECORD("particles_final", "INTEGER", "", true, 2, "... last", SeriesLast(Member(Rec(v), "particle_history"))),
    RECORD("shadow_pf", "INTEGER", "", true, 2, "1: the shadow particle filter ran beside the belief",
           Bool(Shadow(v) != nullptr)),
    RECORD("shadow_initial_particles", "INTEGER", "", true, 2, "its global initialisation's count",
           ShadowJ(v, "initial_particles")),
    RECORD("shadow_localized", "INTEGER", "", true, 2, "it converged at some step of the recovery",
           Shadow(v) ? Bool(Truthy(*Shadow(v), "localized")) : Value{}),
    RECORD("shadow_localized_step", "INTEGER", "steps", true, 2,
           "executed steps at its first convergence (NULL: never; 0: while standing)",
           Shadow(v) && Truthy(*Shadow(v), "localized") ? ShadowJ(v, "localized_step") : Value{}),
    RECORD("shadow_correct", "INTEGER", "", true, 2, "its first convergence was at the true pose",
           Shadow(v) ? Bool(Truthy(*Shadow(v), "localized") && Truthy(*Shadow(v), "correct")) : Value{}),
    RECORD("shadow_wrong", "INTEGER", "", true, 2, "its first convergence was far from the true pose",
           Shadow(v) ? Bool(Truthy(*Shadow(v), "localized") && !Truthy(*Shadow(v), "correct")) : Value{}),
    RECORD("shadow_converged_at_end", "INTEGER", "", true, 2, "converged after the recovery's last step",
           ShadowJ(v, "converged_at_end")),
    RECORD("shadow_correct_at_end", "INTEGER", "", true, 2, "... and at the true pose then",
           ShadowJ(v, "correct_at_end")),
    RECORD("shadow_final_error_m", "REAL", "m", true, 2, "its heaviest cluster's mean at the end against the truth",
           ShadowJ(v, "final_error_m")),
    RECORD("shadow_final_error_rad", "REAL", "rad", true, 2, "", ShadowJ(v, "final_error_rad")),
    RECORD("shadow_clusters_at_end", "INTEGER", "", true, 2, "", ShadowJ(v, "clusters_at_end")),
    RECORD("shadow_updates", "INTEGER", "", true, 2, "its measurement updates (standing + one per executed step)",
           ShadowJ(v, "updates")),
    RECORD("shadow_initial_compute_s", "REAL", "s", false, 2, "its initialisation and standing updates",
           ShadowJ(v, "initial_compute_s")),
    RECORD("shadow_step_compute_s", "REAL", "s", false, 2, "its executed steps' updates and convergence tests",
           ShadowJ(v, "step_compute_s")),
    RECORD("shadow_step_compute_per_step_s", "REAL", "s", false, 2, "... per step",
           ShadowJ(v, "step_compute_per_step_s")),
    RECORD("shadow_particles_mean", "REAL", "", true, 2, "its particle count after each update: mean",
           Shadow(v) ? SeriesMean(Member(*Shadow(v), "particle_history")) : Value{}),
    RECORD("shadow_particles_max", "INTEGER", "", true, 2, "... most",
           Shadow(v) ? SeriesMax(Member(*Shadow(v), "particle_history")) : Value{}),
    RECORD("shadow_particles_final", "INTEGER", "", true, 2, "... last",
           Shadow(v) ? SeriesLast(Member(*Shadow(v), "particle_history")) : Value{}),
    // --- Version 3 (issue 22): how the recovery went, in columns ---
    RECORD("unsolvable_reason", "TEXT", "", true, 3,
           "termination unsolvable: indistinguishable or no_admissible_motion", Text(Rec(v).value("unsolvable_reason", ""))),
    RECORD("exploration_motions", "INTEGER", "", true, 3, "exploratory motions of the recovery",
           J(Member(Rec(v), "exploration"), "motions")),
    RECORD("bumps", "INTEGER", "", true, 3, "steps the bumper stopped", J(Rec(v), "bumps")),
    RECORD("accepted_risk", "REAL", "", true, 3, "the collision chance the planner's choices accepted",
           J(Rec(v), "accepted_risk")),
    RECORD("true_mode_lost_step", "INTEGER", "steps", true, 3,
           "evaluation: the first step after which no mode covered the true pose (NULL: never)",
           Rec(v).value("true_mode_lost_step", -1) < 0 ? Value{} : J(Rec(v), "true_mode_lost_step")),
    RECORD("true_mode_lost_cause", "TEXT", "", true, 3,
           "... how: initial_belief, bump, pruned_unexplained, pruned, impossible, diverged",
           Text(Rec(v).value("true_mode_lost_cause", ""))),
    // --- Version 4 (issue 21): the optimal bound (evaluation only: sim/oracle_bound.hpp, planning/oracle.hpp) ---
    RECORD("oracle_status", "TEXT", "", true, 4,
           "the bound: exact, bound (a lower bound), truncated, indistinguishable, no_wrong_modes, disabled",
           J(Rec(v), "oracle_status")),
    RECORD("oracle_distance_m", "REAL", "m", true, 4,
           "least travel after which every wrong initial mode is contradicted (lattice; NULL: not finite)",
           J(Rec(v), "oracle_distance_m")),
    RECORD("oracle_exact", "INTEGER", "", true, 4, "1: oracle_distance_m is the group Steiner path's; 0: a lower bound",
           J(Rec(v), "oracle_exact")),
    RECORD("oracle_wrong_modes", "INTEGER", "", true, 4, "k - 1: the initial modes outside the correctness tolerances",
           J(Rec(v), "oracle_wrong_modes")),
    RECORD("competitive_ratio", "REAL", "", true, 4,
           "recovery_distance_m / oracle_distance_m (correct localizations only)", J(Rec(v), "competitive_ratio")),
    RECORD("competitive_ratio_dudek", "REAL", "", true, 4,
           "recovery_distance_m / ((k - 1) oracle_distance_m): against Dudek, Romanik and Whitesides' bound",
           J(Rec(v), "competitive_ratio_dudek")),
    RECORD("oracle_compute_s", "REAL", "s", false, 4, "the bound's compute (not planning)", J(Rec(v), "oracle_compute_s")),
    // --- How it ran (the runner's) ---
    TRIAL("wall_s", "REAL", "s", false, "the child process, end to end", v.trial->wall_s),
    TRIAL("peak_rss_kb", "INTEGER", "KiB", false, "the child's peak resident memory (wait4)", v.trial->peak_rss_kb),
    TRIAL("cpu_user_s", "REAL", "s", false, "the child's user CPU time", v.trial->cpu_user_s),
    TRIAL("cpu_sys_s", "REAL", "s", false, "the child's system CPU time", v.trial->cpu_sys_s),
    TRIAL("host", "TEXT", "", false, "the machine that ran the trial", v.trial->host),
    TRIAL("jobs", "INTEGER", "", false, "trials the study ran at once", static_cast<std::int64_t>(v.trial->jobs)),
    TRIAL("concurrent_max", "INTEGER", "", false, "most trials running at once while this one ran",
          static_cast<std::int64_t>(v.trial->concurrent_max)),
    TRIAL("started_at", "TEXT", "", false, "ISO 8601 UTC", v.trial->started_at),
    TRIAL("finished_at", "TEXT", "", false, "ISO 8601 UTC", v.trial->finished_at),
    TRIAL("slurm_job_id", "TEXT", "", false,
          "under Slurm: the job (an array task's: the array's job id, so <job>_<task> names it as sacct does)",
          Text(v.trial->slurm_job_id)),
    TRIAL("slurm_array_task_id", "TEXT", "", false, "", Text(v.trial->slurm_array_task_id)),
};

#undef TRIAL
#undef RECORD

}  // namespace

const std::vector<TrialColumn>& TrialColumns() { return kColumns; }

Row RecordColumnValues(const std::string& mission, const Json& record, int after) {
  TrialView v;
  v.record = &record;
  v.full = mission == "full";
  v.recovery = v.full ? &record.at("recovery") : &record;
  Row row;
  for (const TrialColumn& c : kColumns)
    if (c.from_record && c.since > after) row.emplace_back(c.name, c.value(v));
  return row;
}

std::string TrialColumnsMarkdown() {
  std::ostringstream out;
  out << "| column | type | unit | meaning |\n|---|---|---|---|\n";
  for (const TrialColumn& c : kColumns)
    out << "| `" << c.name << "` | " << c.type << " | " << c.unit << " | " << c.doc
        << (c.deterministic ? "" : " (measured: differs between runs)") << (c.since > 1 ? " (since version " : "")
        << (c.since > 1 ? std::to_string(c.since) + ")" : "") << " |\n";
  return out.str();
}

}  // namespace m3p::store
