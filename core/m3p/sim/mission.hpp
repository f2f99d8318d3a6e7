#pragma once
// The paper's whole simulation (section V, steps 1-6) as one episode:
//   1. a FIRM feedback policy drives the robot from the start towards the goal;
//   2. on the way the true robot is kidnapped once (the scenario's kidnap_trigger), without telling
//      the estimator; the innovation-based lost detector watches the EKF;
//   3. when it fires, the belief switches to the Gaussian mixture of Algorithm 1;
//   4. NBM3P runs until one mode is left (sim/recovery.hpp);
//   5. the belief switches back to that mode's Gaussian, which joins the roadmap as a new node with
//      Monte Carlo edges to its neighbours, and dynamic programming is solved again;
//   6. FIRM takes the robot to the goal.
// The episode is a function of (scenario, planner configuration, FIRM parameters, seed), whatever
// the thread count; the execution noise of step k comes from the stream (seed, kExecution, k).

#include <cstdint>
#include <string>
#include <vector>

#include "m3p/firm/firm.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

struct MissionPhase {
  std::string name;  ///< "firm", "lost", "nbm3p", "firm"
  int start_step = 0;
  int end_step = 0;
  double compute_s = 0;  ///< planning compute spent in the phase
};

struct MissionRecord {
  std::string scenario;
  std::uint64_t seed = 0;
  int threads = 1;
  bool reached_goal = false;
  bool collided = false;
  /// "goal" (the belief in the goal's funnel and the true robot within mission.goal_tolerance_m of the
  /// goal), "false_goal" (the belief in the funnel, the true robot farther away), "goal_funnel_missed", "collision", "step_limit" (the mission's), "not_localized" (the
  /// recovery ended without localizing: recovery.termination says why, e.g. "unsolvable"),
  /// "unreachable", "lost_again" (lost after a recovery), "edge_failed" (FirmParams::TimeoutPolicy::kFail)
  std::string termination;
  int steps = 0;
  double distance_m = 0.0;  ///< path length of the true robot (the kidnapping's jump excluded)
  int kidnapped_at_step = -1;
  int lost_detected_at_step = -1;
  bool roadmap_loaded = false;
  double roadmap_build_s = 0.0;
  int roadmap_nodes = 0;
  int roadmap_edges = 0;
  int roadmap_unobservable_nodes = 0;  ///< nodes that see too few landmarks to be localized
  double roadmap_mean_edge_success = 0.0;  ///< the edges' Monte Carlo success fractions, mean (the first roadmap)
  double policy_solve_s = 0.0;         ///< dynamic programming, all solves
  double rejoin_s = 0.0;               ///< adding the localized belief to the roadmap (Monte Carlo edges)
  std::vector<MissionPhase> timeline;
  int stabilizer_timeouts = 0;    ///< FIRM edges whose belief missed the target funnel by the step limit
  bool recovered = false;         ///< NBM3P localized the robot
  bool recovery_correct = false;  ///< ... to the true pose
  RecoveryRecord recovery;
  std::vector<int> initial_policy_nodes;  ///< FIRM node path from the start
  std::vector<int> final_policy_nodes;    ///< FIRM node path from the rejoined belief
  std::vector<Pose> true_path;            ///< the true pose after every step (index 0: start)
  Pose final_true_pose = Pose::Zero();
  double goal_error_m = 0.0;
  double wall_s = 0.0;
};

/// Receives the mission as it unfolds (for pictures). The recovery's callbacks come through the
/// EpisodeObserver base.
class MissionObserver : public EpisodeObserver {
 public:
  virtual void OnInitialPolicy(const FirmRoadmap& /*roadmap*/, const std::vector<int>& /*path*/,
                               const Pose& /*truth*/) {}
  virtual void OnFirmStep(int /*step*/, const Pose& /*truth*/, const Gaussian& /*estimate*/) {}
  virtual void OnKidnap(int /*step*/, const Pose& /*before*/, const Pose& /*after*/, const Gaussian& /*estimate*/) {}
  virtual void OnLost(int /*step*/, const Pose& /*truth*/, const Gaussian& /*estimate*/) {}
  virtual void OnRejoin(const FirmRoadmap& /*roadmap*/, int /*node*/, const std::vector<int>& /*path*/,
                        const Pose& /*truth*/) {}
  virtual void OnMissionEnd(const MissionRecord& /*record*/, const FirmRoadmap& /*roadmap*/) {}
};

/// The FIRM roadmap of a mission: a prefix of the seed's roadmap node sequence (the nodes the
/// uniqueness graph is built on), then the start and the goal. The prefix holds at least
/// max(scenario min_roadmap_nodes, firm.min_nodes) nodes and grows by firm.node_batch (up to
/// firm.max_nodes) until the start reaches the goal along candidate edges; only then are the edges'
/// Monte Carlo statistics computed.
FirmRoadmap BuildMissionRoadmap(const RecoveryWorld& world, const PlannerConfig& config, const FirmParams& firm,
                                std::uint64_t seed, const Executor& executor);

/// The index of the roadmap node at `pose` (1e-6 tolerance), adding it (AddBeliefNode with its
/// stationary covariance) when there is none.
int FindOrAddNode(FirmRoadmap* roadmap, const Models& models, const Pose& pose, const FirmParams& firm,
                  std::uint64_t seed, const Executor& executor);

/// Runs the mission. `roadmap`: a prebuilt or loaded roadmap (nullptr: build it, timed in
/// roadmap_build_s); the scenario's start and goal are found in it or added to it.
/// `offline_roadmap`: receives the roadmap as it was before the localized belief joined it (with
/// start and goal), for saving and reuse.
MissionRecord RunMission(const RecoveryWorld& world, const PlannerConfig& config, const FirmParams& firm,
                         const MissionParams& params, std::uint64_t seed, const Executor& executor,
                         MissionObserver* observer = nullptr, const FirmRoadmap* roadmap = nullptr,
                         FirmRoadmap* offline_roadmap = nullptr, const RecoveryPlanner* planner = nullptr);

}  // namespace m3p
