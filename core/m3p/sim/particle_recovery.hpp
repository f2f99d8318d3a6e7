#pragma once
// The particle-filter baseline inside a recovery (issue 7): the particle set as the robot's belief.
//
// PlannerConfig::belief = "particles" (presets `pf`, and `pf-random` with the random policy): the
// belief is a ParticleFilter (belief/particle_filter.hpp) with config.particle_filter and the
// mixture's measurement rules (config.gmm.measurement). At each replan its clusters become the modes
// (ModesFromClusters) that the configured planner's target selection, candidate generation and
// rollouts act on: the same MultiModalPlanner code as for the mixture, not a copy. Execution
// updates the particles; localized = converged (ParticleFilter::Converged); Algorithm 3's replan
// rules are the mixture loop's, with the count of clusters of at least pf.min_cluster_weight in
// place of the number of modes.
//
// The initial belief: global initialisation, then the observations of the standing robot (the
// stream Algorithm 1 uses, (seed, kInitialSensing, step, iteration)) until the cluster count has been
// the same for initial_belief.stable_iterations observations (at most initial_belief.max_iterations),
// the rule Algorithm 1 applies to the number of modes.

#include <cstdint>
#include <memory>
#include <vector>

#include "m3p/belief/particle_filter.hpp"
#include "m3p/planning/path_processing.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

/// The particle filter of config for this world (its models, config.particle_filter, seed).
ParticleFilter MakeParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed);

/// The clusters of at least params.min_cluster_weight (the hypotheses).
std::vector<ParticleCluster> Hypotheses(const std::vector<ParticleCluster>& clusters,
                                        const ParticleFilterParams& params);

/// The modes the planner acts on: one per hypothesis (Hypotheses), weights renormalised, mean and
/// covariance as clustered, the covariance plus the floor kernel's (a cluster of near-identical
/// particles is still a proper Gaussian for the rollouts' EKFs), labels = the clusters' ranks.
GaussianMixture ModesFromClusters(const std::vector<ParticleCluster>& clusters, const ParticleFilterParams& params);

/// What every recovery loop (mixture or particles) starts with: the record's identity fields, and
/// the planner and path post-processor of the configuration, checked (InputError on a bad controls
/// kind or tracking parameter).
struct RecoveryStart {
  RecoveryRecord record;
  std::unique_ptr<MultiModalPlanner> planner;
  std::unique_ptr<PathPostProcessor> post;
};
RecoveryStart StartRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                            const Executor& executor, const Pose& kidnap_pose);

/// What one executed control did to the true robot.
enum class StepOutcome {
  kMoved,     ///< the robot moved; *z is the observation at the new pose
  kBumped,    ///< bump_sensing: the step would have put the robot into an obstacle, the bumper stopped it
              ///< where it was (pose unchanged); *z is the observation there
  kCollided,  ///< no bump sensing: the robot is in collision (record->collided is set)
};

/// Algorithm 3, line 6, on the simulated true robot, as both recovery loops execute it: control u with
/// the execution noise of the stream (seed, kExecution, robot->step); the distance is added to the
/// record and robot->step advances (also on a bump, which counts in record->bumps).
StepOutcome ExecuteOnTrueRobot(const RecoveryWorld& world, std::uint64_t seed, const Control& u, RobotState* robot,
                               RecoveryRecord* record, std::vector<LandmarkObservation>* z, bool bump_sensing);

/// The candidates and the choice of one replan into its record (labels, paths, controls, Ceres
/// refinement counts, which are also summed into the recovery's record, scores and the chosen
/// candidate), as both recovery loops record them.
void RecordCandidates(const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice, ReplanRecord* replan,
                      RecoveryRecord* recovery);

/// The verdict both recovery loops end with: the final estimate (the heaviest mode's mean, when there
/// is a mode), its error against the true pose, correct (localized, no collision, within the
/// execution's tolerances) and wrong_localization (localized, no collision, not correct).
void FinishVerdict(const GaussianMixture& belief, const Pose& truth, const ExecutionParams& execution,
                   RecoveryRecord* record);

/// Recover() with the particle set as the belief (see the header comment); the same arguments,
/// record and observer calls. *final_belief receives the modes of the final clusters.
RecoveryRecord RecoverOnParticles(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                                  const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                                  GaussianMixture* final_belief = nullptr);

}  // namespace m3p
