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
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/planning/decision.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p {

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
  std::vector<int> kld_bound_history;  ///< KLD-sampling's unclamped bound after each update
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
  std::vector<int> kld_bound_history;  ///< belief "particles": KLD-sampling's unclamped bound after each step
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
  /// The robot sensed bumps (its scenario robot has a bumper and execution.bumper is true).
  bool bumper = false;
  /// With a bumper: steps the bumper stopped (the robot stayed at the contact).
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
  // The optimal bound (evaluation only, oracle.enabled; sim/oracle_bound.hpp, planning/oracle.hpp): from
  // the generated belief's modes and the true pose.
  bool oracle_computed = false;
  /// "exact", "bound", "truncated", "indistinguishable", "no_wrong_modes" (OracleResult::status)
  std::string oracle_status;
  bool oracle_exact = false;  ///< oracle_distance_m is the group Steiner path's (else a lower bound)
  /// Least travel after which every wrong mode has been contradicted [m] (NaN: none is finite).
  double oracle_distance_m = std::numeric_limits<double>::quiet_NaN();
  int oracle_wrong_modes = 0;           ///< k - 1: the generated modes outside the correctness tolerances
  std::size_t oracle_lattice_states = 0;  ///< states the bound's Dijkstra settled
  double oracle_compute_s = 0.0;
  /// distance_m / oracle_distance_m, for a correct localization with a positive finite bound.
  std::optional<double> competitive_ratio;
  /// distance_m / ((k - 1) oracle_distance_m): against Dudek, Romanik and Whitesides' (k - 1) x bound.
  std::optional<double> competitive_ratio_dudek;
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

/// The receding-horizon loop (Algorithm 3) over the configured belief (belief/belief.hpp) and planner
/// (planning/decision.hpp), both found in the registry (sim/registry.hpp): the belief is generated at
/// robot->truth (Algorithm 1 for the mixture), then the loop decides, executes one control on the true
/// robot, updates the belief (move or bump, observe, free space) and replans when NextReplan says
/// (sim/replan_trigger.hpp), until the belief is localized, the true robot collides, `max_steps` more
/// steps have run, or the recovery ends early ("unsolvable", "no_candidates", "compute_budget"). The
/// evaluation against the truth is an observer of the loop (sim/truth_monitor.hpp) that the planner
/// never sees. Advances *robot; the belief's hypotheses at the end are left in *final_belief when
/// given. The record's steps and mode history count from this call. `start_belief` (tests, studies of
/// a given belief): start from this mixture instead of generating the belief (belief gmm only). With
/// config.shadow_pf.enabled the shadow particle filter follows the episode's data. `planner`: decide with
/// this planner instead of the registry's config.planner (a planner written elsewhere, e.g. in Python;
/// the record names it config.planner all the same).
RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief = nullptr, const GaussianMixture* start_belief = nullptr,
                       const RecoveryPlanner* planner = nullptr);

/// The configuration as an episode on `scenario` runs it: execution.bump_sensing is the scenario robot's
/// bumper when execution.bumper allows it.
PlannerConfig EffectiveConfig(const Scenario& scenario, const PlannerConfig& config);

/// What one executed control did to the true robot.
enum class StepOutcome {
  kMoved,     ///< the robot moved; *z is the observation at the new pose
  kBumped,    ///< bump_sensing: the step would have put the robot into an obstacle, the bumper stopped it
              ///< where it was (pose unchanged); *z is the observation there
  kCollided,  ///< no bump sensing: the robot is in collision (record->collided is set)
};

/// Algorithm 3, line 6, on the simulated true robot: control u with the execution noise of the stream
/// (seed, kExecution, robot->step); the distance is added to the record and robot->step advances (also
/// on a bump, which counts in record->bumps).
StepOutcome ExecuteOnTrueRobot(const RecoveryWorld& world, std::uint64_t seed, const Control& u, RobotState* robot,
                               RecoveryRecord* record, std::vector<LandmarkObservation>* z, bool bump_sensing);

/// The particle filter of config for this world (its models, config.particle_filter, seed): the
/// belief "particles" and the shadow filter.
ParticleFilter MakeParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed);

/// Runs one recovery from the scenario's kidnap pose.
RecoveryRecord RunRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

/// Convenience: builds the RecoveryWorld for (scenario, config, seed) and runs the recovery.
RecoveryRecord RunRecovery(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

}  // namespace m3p
