#pragma once
// One kidnapped-robot recovery episode (Algorithm 3, receding horizon), from the kidnap pose until
// a single mode is left or the step limit is reached:
//   - the belief is generated with Algorithm 1 while the robot stands at the kidnap pose;
//   - at each replan the planner's three phases run (targets, candidates, choice) and are timed;
//   - the chosen policy is executed on the true robot with noisy motion and sensing, the belief is
//     updated every step, and a replan happens when the number of modes changes, when a look-ahead
//     of `lookahead_steps` foresees a surviving mode colliding, or when the policy is used up.
// The true robot's noise at step k comes from the stream (seed, kExecution, k), Algorithm 1's
// sensing from (seed, kInitialSensing, step, iteration), candidates from (seed, kCandidate, replan, mode
// label): the record is a function of (scenario, config, seed), whatever the executor's threads.
// Timing and observation live here, in the runner, not in the algorithms.

#include <cstdint>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p {

struct ReplanRecord {
  int step = 0;        ///< executed steps before this replan
  std::string reason;  ///< "initial", "modes_changed", "lookahead_collision", "policy_done", "observation_changed"
  /// "nbm3p" (Algorithms 4-6), "exploration" (an exploratory motion, planning/exploration.hpp), or
  /// "none" (nothing admissible: the recovery ends here)
  std::string kind = "nbm3p";
  int modes_before = 0;
  std::vector<int> mode_labels;       ///< labels of the modes alive at this replan
  std::vector<int> targets;           ///< target node per mode (-1: none eligible)
  std::vector<int> candidate_labels;  ///< source mode label of each candidate
  int candidates = 0;
  int chosen = -1;               ///< index into the candidates
  int chosen_source_label = -1;  ///< label of the mode the chosen policy was planned from
  int chosen_steps = 0;          ///< length of the chosen policy
  double best_score = 0.0;
  std::vector<double> scores;
  std::vector<double> risks;        ///< per candidate: weight of the hypotheses whose own robot collides
  double chosen_risk = 0.0;         ///< risk of the chosen policy (or exploratory motion)
  double chosen_information = 0.0;  ///< its expected information (modes, or nats for exploration)
  bool informative = false;         ///< the choice is expected to tell modes apart
  int targets_per_mode = 1;         ///< targets per mode the candidates were planned for
  double targets_s = 0.0;
  /// Compute of the candidate (RRT*, post-processing, controls) and rollout tasks, each summed over
  /// threads: the two phases run as one pipeline (MultiModalPlanner::PlanAndChoose) and overlap.
  double candidates_s = 0.0;
  double rollouts_s = 0.0;
  double pipeline_s = 0.0;  ///< wall time of candidates and rollouts together
  double span_s = 0.0;      ///< their critical path (wall time with unlimited threads)
  double compute_s = 0.0;   ///< wall time of the replan: targets + pipeline
  // Path post-processing and controls, one entry per candidate (in candidate order).
  std::vector<PathRefinementStats> candidate_paths;
  std::vector<std::string> candidate_controls;  ///< "track" or "turn_and_drive"
  int refinements = 0;           ///< candidates whose path an optimiser refined (PathRefinementStats::attempted)
  int refinements_rejected = 0;  ///< ... whose refinement failed the validity check (input path kept)
  int tracking_fallbacks = 0;    ///< candidates whose tracked trajectory failed the check (turn-and-drive used)
  double refine_s = 0.0;         ///< sum of the candidates' refinement times (part of candidates_s)
};

/// The shadow particle filter of a recovery (issue 7; sim/shadow_filter.hpp): the particle-filter
/// baseline run on exactly the controls and observations the mixture received, from the same moment
/// (the first observation of Algorithm 1), so that the two representations meet identical data.
struct ShadowFilterRecord {
  std::size_t initial_particles = 0;   ///< particles of its global initialisation
  bool localized = false;              ///< it converged at some step of the episode
  int localized_step = -1;             ///< executed steps when it first converged (0: during Algorithm 1)
  bool correct = false;                ///< its first convergence was within the `correct` tolerances
  bool converged_at_end = false;       ///< converged after the episode's last step ...
  bool correct_at_end = false;         ///< ... and within the tolerances of the true pose then
  Pose final_estimate = Pose::Zero();  ///< mean of its heaviest cluster at the end
  double final_error_m = 0.0;
  double final_error_rad = 0.0;
  int clusters_at_end = 0;            ///< clusters of at least pf.min_cluster_weight at the end
  int updates = 0;                    ///< measurement updates (Algorithm 1's observations + executed steps)
  double initial_compute_s = 0.0;     ///< global initialisation + the updates during Algorithm 1
  double step_compute_s = 0.0;        ///< motion + measurement updates of the executed steps
  std::vector<int> particle_history;  ///< particle count after each update
  std::vector<int> cluster_history;   ///< cluster count (>= pf.min_cluster_weight) after each update
};

struct RecoveryRecord {
  std::string scenario;
  std::string planner;
  std::string belief = "gmm";  ///< "gmm" or "particles" (PlannerConfig::belief)
  std::uint64_t seed = 0;
  int threads = 1;
  bool localized = false;           ///< one mode left
  bool correct = false;             ///< ... and within the tolerances of the true pose
  bool wrong_localization = false;  ///< one mode left, far from the truth: a failure, the worst one
  bool collided = false;            ///< the true robot hit an obstacle
  /// "localized" (one mode left, whether right or wrong: see correct / wrong_localization),
  /// "step_limit", "collision", "no_candidates", "empty_belief", "unsolvable" (see unsolvable_reason),
  /// "compute_budget"
  std::string termination;
  /// Why the recovery was judged unsolvable: "indistinguishable" (every mode has a twin that no roadmap
  /// node tells apart) or "no_admissible_motion" (no candidate and no exploratory motion within the
  /// collision-risk bound is expected to tell the modes apart).
  std::string unsolvable_reason;
  int steps = 0;
  double distance_m = 0.0;           ///< path length of the true robot
  double belief_generation_s = 0.0;  ///< Algorithm 1 (particles: global initialisation + standing updates)
  double belief_update_s = 0.0;      ///< the belief's motion + measurement updates of the executed steps
  double planning_compute_s = 0.0;   ///< belief generation + every replan
  double wall_s = 0.0;               ///< the whole episode, simulation included
  // Algorithm 1.
  std::size_t initial_samples = 0;
  std::size_t initial_prefilter_survivors = 0;
  int initial_iterations = 0;
  int initial_modes = 0;
  std::vector<Pose> initial_mode_means;
  // Receding horizon.
  std::vector<ReplanRecord> replans;
  std::vector<int> mode_history;      ///< number of modes after each step (index 0: after Algorithm 1)
  std::vector<int> particle_history;  ///< belief "particles": particle count after each step (index 0 as above)
  // Path post-processing over every replan (sums of the ReplanRecord fields of the same names).
  int refinements = 0;
  int refinements_rejected = 0;
  int tracking_fallbacks = 0;
  double refine_s = 0.0;
  Pose kidnap_pose = Pose::Zero();
  Pose final_true_pose = Pose::Zero();
  Pose final_estimate = Pose::Zero();  ///< mean of the heaviest mode at the end
  double final_error_m = 0.0;
  double final_error_rad = 0.0;
  int uniqueness_nodes = 0;
  int uniqueness_edges = 0;
  // Information first (planning/exploration.hpp).
  int exploration_motions = 0;  ///< exploratory motions chosen
  int exploration_steps = 0;    ///< steps executed in them
  /// execution.bump_sensing: steps the bumper stopped (the robot stayed at the contact).
  int bumps = 0;
  /// 1 - prod_k (1 - r_k) over the risks r_k of every executed choice: the chance, as the planner saw
  /// it, that one of the collisions it accepted would have been the robot's.
  double accepted_risk = 0.0;
  /// When the recovery ended "unsolvable" (no_admissible_motion): the smallest collision risk an
  /// informative exploratory motion would have had (> 1: none was informative at any risk).
  double required_risk = 0.0;
  // The truth as the simulation knows it (evaluation only; the planner never sees it).
  /// First step after which no mode is consistent with the true pose (the truth within the
  /// correctness tolerances of the mean, or inside its chi-square 0.999 ellipsoid); -1: never.
  int true_mode_lost_step = -1;
  /// How it was lost: "initial_belief" (Algorithm 1 has no mode there), "pruned_unexplained" (the
  /// weight update removed it at a step where it could not explain a measurement: an unexpected
  /// observation or a certain landmark missed), "pruned" (removed otherwise), "bump" (the bump
  /// measurement removed it: its prediction did not explain the contact), "impossible" (its mean
  /// entered an obstacle), "diverged" (it survives, but no longer covers the truth).
  std::string true_mode_lost_cause;
  bool shadow_enabled = false;  ///< shadow_pf.enabled: shadow_pf below was filled
  ShadowFilterRecord shadow_pf;
};

/// Receives the episode as it unfolds (for drawing, logging). All callbacks are optional.
class EpisodeObserver {
 public:
  virtual ~EpisodeObserver() = default;
  virtual void OnInitialBelief(const GaussianMixture& /*belief*/, const Pose& /*true_pose*/) {}
  virtual void OnReplan(const GaussianMixture& /*belief*/, const std::vector<int>& /*targets*/,
                        const std::vector<CandidatePolicy>& /*candidates*/, const PolicyChoice& /*choice*/,
                        const ReplanRecord& /*record*/) {}
  virtual void OnStep(int /*step*/, const Pose& /*true_pose*/, const GaussianMixture& /*belief*/) {}
  /// The data of one measurement update, before the belief receives it: the control executed before
  /// the observation (nullptr while the robot stands still for the initial belief) and the
  /// observation. `step` counts the executed steps of this recovery.
  virtual void OnSensorData(int /*step*/, const Control* /*control*/, const std::vector<LandmarkObservation>& /*z*/) {}
};

/// The planner named by config.planner ("nbm3p" or "random"); throws InputError for others.
std::unique_ptr<MultiModalPlanner> MakeMultiModalPlanner(const PlannerConfig& config);

/// Shared, immutable per-scenario state (collision map, models, uniqueness graph), built once and
/// reusable across episodes and threads.
class RecoveryWorld {
 public:
  RecoveryWorld(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed);
  const Scenario& scenario() const { return *scenario_; }
  const CollisionMap& map() const { return map_; }
  const UnicycleModel& motion() const { return motion_; }
  const LandmarkSensor& sensor() const { return sensor_; }
  const UniquenessGraph& graph() const { return graph_; }
  Models models() const { return Models{&map_, &motion_, &sensor_, scenario_->robot_radius_m}; }

 private:
  const Scenario* scenario_;
  CollisionMap map_;
  UnicycleModel motion_;
  LandmarkSensor sensor_;
  UniquenessGraph graph_;
};

/// The true robot as the simulation sees it: its pose and the global step counter (the execution
/// noise of step k comes from the stream (seed, kExecution, k)).
struct RobotState {
  Pose truth = Pose::Zero();
  int step = 0;
};

/// Runs Algorithm 1 at robot->truth, then the receding-horizon loop until one mode is left, the
/// true robot collides, or `max_steps` more steps have run (or the recovery ends early: "unsolvable",
/// "compute_budget"). Advances *robot; the belief at the end is left in *final_belief when given. The
/// record's steps and mode history count from this call. `start_belief` (tests, studies of a given
/// belief): start from this belief instead of running Algorithm 1.
/// With config.belief == "particles" the loop of sim/particle_recovery.hpp runs instead (no
/// start_belief); with config.shadow_pf.enabled the shadow particle filter follows the episode's data.
RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief = nullptr, const GaussianMixture* start_belief = nullptr);

/// Runs one recovery from the scenario's kidnap pose.
RecoveryRecord RunRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

/// Convenience: builds the RecoveryWorld for (scenario, config, seed) and runs the recovery.
RecoveryRecord RunRecovery(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

}  // namespace m3p
