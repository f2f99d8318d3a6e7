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
  std::string reason;  ///< "initial", "modes_changed", "lookahead_collision", "policy_done"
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

struct RecoveryRecord {
  std::string scenario;
  std::string planner;
  std::uint64_t seed = 0;
  int threads = 1;
  bool localized = false;   ///< one mode left
  bool correct = false;     ///< ... and within the tolerances of the true pose
  bool collided = false;    ///< the true robot hit an obstacle
  std::string termination;  ///< "localized", "step_limit", "collision", "no_candidates", "empty_belief"
  int steps = 0;
  double distance_m = 0.0;  ///< path length of the true robot
  double belief_generation_s = 0.0;
  double planning_compute_s = 0.0;  ///< belief generation + every replan
  double wall_s = 0.0;              ///< the whole episode, simulation included
  // Algorithm 1.
  std::size_t initial_samples = 0;
  std::size_t initial_prefilter_survivors = 0;
  int initial_iterations = 0;
  int initial_modes = 0;
  std::vector<Pose> initial_mode_means;
  // Receding horizon.
  std::vector<ReplanRecord> replans;
  std::vector<int> mode_history;  ///< number of modes after each step (index 0: after Algorithm 1)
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
/// true robot collides, or `max_steps` more steps have run. Advances *robot; the belief at the end
/// is left in *final_belief when given. The record's steps and mode history count from this call.
RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief = nullptr);

/// Runs one recovery from the scenario's kidnap pose.
RecoveryRecord RunRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

/// Convenience: builds the RecoveryWorld for (scenario, config, seed) and runs the recovery.
RecoveryRecord RunRecovery(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer = nullptr);

}  // namespace m3p
