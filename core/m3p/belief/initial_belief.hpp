#pragma once
// Algorithm 1 of the paper: generating the multi-modal belief once the robot knows it is lost.
//
//   1. Sample valid states uniformly: a regular lattice over the bounds (spacing_m in x and y,
//      heading_step_rad in heading) shifted by a seeded random offset, keeping the poses whose robot
//      disk is collision free. A lattice rather than independent draws guarantees that every pose
//      lies within half a cell of a sample, so each true hypothesis has a sample in its basin.
//   2. Each sample becomes a mode N(sample, Sigma_0) with uniform weight.
//   3. While the number of modes has not converged: the stationary robot senses, every mode is
//      updated (its EKF and its weight, Algorithm 2), light modes are removed and near-identical
//      ones merged.
//
// Choices where the paper is silent (documented in profiles/ALGORITHMS.md):
//   - Before the first full update every sample is scored by the association counts and the
//     Mahalanobis distance at its prior, and samples more than `prefilter_log_ratio` below the best
//     are dropped; only survivors pay for the EKF update. This is a cheaper evaluation of the same
//     likelihood (the iterated fit of Algorithm 1's updates, prefilter_iterations, without the
//     state update), lenient enough never to drop a sample in a true basin.
//   - While thousands of samples remain, "below delta_w" is read relative to the heaviest mode (no
//     mode of 10^4 can reach 1% of the total); the final belief is pruned with the absolute delta_w.
//     As in execution (gmm.prune_rule unexplained), a mode that has explained every observation is
//     kept unless it is far lighter (explained_relative_delta_w): one unlucky first look must not
//     remove the truth's modes in favour of a look-alike that happens to fit it better.
//   - Updates inside Algorithm 1 are iterated EKF updates (iekf_iterations): a sample up to half a
//     cell off its hypothesis is far outside the EKF's linear range.
//   - Converged = the same number of modes for `stable_iterations` consecutive observations.

#include <cstdint>
#include <functional>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

struct InitialBeliefParams {
  double spacing_m = 0.5;                   ///< lattice spacing in x and y
  double heading_step_rad = 0.5235987756;   ///< lattice spacing in heading (30 degrees)
  double sigma_position_m = 0.3;            ///< Sigma_0 position std
  double sigma_heading_rad = 0.3490658504;  ///< Sigma_0 heading std (20 degrees)
  double prefilter_log_ratio = 13.8;        ///< drop samples with log-likelihood below best - this
  int prefilter_iterations = 5;             ///< iterated-EKF iterations of the prefilter's fit (1: the plain EKF's)
  double relative_delta_w = 0.01;           ///< prune below this fraction of the heaviest mode
  /// With gmm.prune_rule unexplained, a mode that has explained every observation goes only below this
  /// fraction of the heaviest (e^-13.8, the prefilter's ratio; relative_delta_w: every mode alike).
  double explained_relative_delta_w = 1e-6;
  int iekf_iterations = 5;
  /// Gauss-Newton iterations of the final batch fit (0: off). The sequential updates linearise each
  /// look at a different estimate, and with one landmark in view that gives a mode spurious
  /// information about the rotation of the pose about the landmark (which range and bearing do not
  /// see): office:10037 random 42001 left Algorithm 1 with 0.09 rad of spread along that rotation
  /// where Sigma_0 alone allows 0.27. The batch fit redoes each mode as the MAP of its lattice
  /// sample's prior N(sample, Sigma_0) and all its looks, every look linearised at the same estimate,
  /// so the information along an unobservable direction is Sigma_0's and no more. On by default
  /// since the eighth session (ALGORITHMS.md, "One landmark in view"): six_corridor seeds 45470 and
  /// 45531 localized wrong without it, from truth modes Algorithm 1 had left 3x too sure along the
  /// rotation about their one landmark.
  int batch_refit_iterations = 5;
  int max_iterations = 40;
  int stable_iterations = 3;
  int wall_subcells = 4;  ///< a colliding lattice point's cell is searched on this n x n sub-lattice (0: dropped)
  std::size_t parallel_grain = 256;  ///< samples per task in the prefilter
};

/// The fields of InitialBeliefParams as parameters (sim/params.cpp mounts them as "initial_belief.*").
const ParamDecls<InitialBeliefParams>& InitialBeliefParamDecls();

struct InitialBeliefResult {
  GaussianMixture belief;
  std::size_t lattice_poses = 0;        ///< lattice points inside the bounds
  std::size_t samples = 0;              ///< valid (collision-free) samples
  std::size_t prefilter_survivors = 0;  ///< samples that entered the first full update
  int iterations = 0;                   ///< observations used
  bool converged = false;
  std::vector<int> modes_per_iteration;
};

/// Returns the robot's observation number `iteration` (0, 1, ...) while it stands still.
using SenseFn = std::function<void(int iteration, std::vector<LandmarkObservation>* z)>;

/// Step 1: the valid lattice poses, in lattice order (rows of the lattice run through `ex`; the poses
/// are the same at any thread count).
std::vector<Pose> SampleLatticePoses(const CollisionMap& map, double robot_radius_m, const InitialBeliefParams& params,
                                     std::uint64_t seed, std::size_t* lattice_poses = nullptr,
                                     const Executor& ex = Serial());

InitialBeliefResult GenerateInitialBelief(const CollisionMap& map, double robot_radius_m, const LandmarkSensor& sensor,
                                          const UnicycleModel& motion, const GmmParams& gmm,
                                          const InitialBeliefParams& params, std::uint64_t seed, const SenseFn& sense,
                                          const Executor& ex = Serial());

}  // namespace m3p
