#pragma once
// The belief seam of the receding-horizon loop (Algorithm 3, sim/recovery.hpp): what the loop, the
// planners and the observers need of the robot's belief, whatever represents it. Implementations:
//   - MixtureBelief (belief/mixture_belief.hpp): the paper's Gaussian mixture, one EKF per mode
//     (Algorithms 1 and 2);
//   - ParticleBelief (belief/particle_belief.hpp): the particle filter, its clusters as the hypotheses.
// The loop calls only this interface (tests/belief_test.cpp runs every implementation through the
// same properties); sim/registry.hpp names them ("gmm", "particles") and builds them from a
// configuration.
//
// Hypotheses: the belief as weighted Gaussian modes (a GaussianMixture), the form every planner
// plans on. Their labels are stable: a hypothesis keeps its label from step to step, a new one gets a
// label never used before in the episode (planners key their random streams and their memory of
// visited targets on labels; the evaluation follows the truth's hypothesis by its label).
//
// One executed step is three calls, in this order, so that an observer can tell which evidence
// removed a hypothesis:
//   1. Move(u) (the robot executed u) or Bump(u) (the bumper stopped u: the robot did not move);
//   2. Observe(z) (the landmark observation at the new pose);
//   3. ApplyFreeSpace(...) (the robot is free: hypotheses where it would collide are impossible).
// Not thread safe; the executor parallelises inside a call, with results independent of its threads.

#include <cstddef>
#include <optional>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/models/landmark_sensor.hpp"

namespace m3p {

/// The bump measurement: control u was commanded and the bumper stopped the robot where it was.
/// A hypothesis explains the bump when u drives its robot disk, grown by a tolerance, into an obstacle
/// (the tolerance: tolerance_sigmas standard deviations of the hypothesis' predicted position, clamped
/// to [min_tolerance_m, max_tolerance_m]; GaussianMixture::ApplyBump).
struct BumpEvidence {
  double robot_radius_m = 0.0;
  double tolerance_sigmas = 3.0;
  double min_tolerance_m = 0.05;
  double max_tolerance_m = 0.5;
  /// The mixture also updates each kept mode with the contact as a measurement of its distance to it.
  bool contact_update = true;
};

/// "The robot is free": the hypotheses where its disk would collide are impossible.
struct FreeSpaceEvidence {
  enum class Rule {
    kConfigured,  ///< the belief's own impossible-mode rule (GmmParams::impossible_rule)
    kDisk,        ///< the disk of radius_m, shrunk by max(min_margin_m, margin_sigmas x sigma_p), collides
  };
  Rule rule = Rule::kConfigured;
  double radius_m = 0.0;
  double margin_sigmas = 0.0;
  double min_margin_m = 0.0;
};

/// What generating the belief at the standing robot did (Algorithm 1 or its particle equivalent).
struct BeliefGenerationStats {
  std::size_t samples = 0;              ///< lattice samples (mixture) or particles of the global initialisation
  std::size_t prefilter_survivors = 0;  ///< samples that entered the first full update (mixture)
  int iterations = 0;                   ///< observations used
};

class Belief {
 public:
  virtual ~Belief() = default;

  /// The registry key of the implementation ("gmm", "particles").
  virtual const char* kind() const = 0;

  /// Generates the belief while the robot stands still, from the observations `sense` returns
  /// (iteration 0, 1, ...), until the implementation's convergence rule holds.
  virtual BeliefGenerationStats Generate(const SenseFn& sense, const Executor& ex) = 0;
  /// Starts from a given mixture instead (tests, studies of a given belief); InputError where the
  /// implementation cannot represent one.
  virtual void StartFrom(const GaussianMixture& belief) = 0;

  /// The hypotheses (see the header comment). Valid until the next mutation.
  virtual const GaussianMixture& hypotheses() const = 0;
  std::size_t size() const { return hypotheses().size(); }
  bool empty() const { return hypotheses().empty(); }
  /// A single hypothesis is left (mixture) or the filter has converged (particles).
  virtual bool Localized() const = 0;
  /// The particle count, for beliefs made of particles.
  virtual std::optional<std::size_t> particles() const { return std::nullopt; }
  /// KLD-sampling's unclamped bound after the last update, for beliefs made of particles.
  virtual std::optional<std::size_t> kld_bound() const { return std::nullopt; }

  virtual void Move(const Control& u, const Executor& ex) = 0;
  virtual void Bump(const Control& u, const BumpEvidence& evidence, const Executor& ex) = 0;
  virtual void Observe(const std::vector<LandmarkObservation>& z, const Executor& ex) = 0;
  virtual void ApplyFreeSpace(const FreeSpaceEvidence& evidence) = 0;

  /// The hypotheses at the end of the episode (the belief is left empty).
  virtual GaussianMixture TakeHypotheses() = 0;
};

}  // namespace m3p
