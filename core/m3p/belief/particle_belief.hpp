#pragma once
// The particle filter behind the Belief seam (belief/belief.hpp): the particle-filter baseline of
// issue 7 as the robot's belief, on the mixture's models and measurement rules.
//   Generate: global initialisation, then the observations of the standing robot until the number of
//     hypotheses has been the same for stable_iterations observations (at most max_iterations), or
//     the filter has converged: the rule Algorithm 1 applies to the number of modes.
//   Move: ParticleFilter::Predict. Bump: ParticleFilter::ApplyBump (the particles where u would not
//     have bumped are ruled out; the others stay where they were).
//   Observe: ParticleFilter::Update, then the clusters of at least min_cluster_weight become the
//     hypotheses (ModesFromClusters).
//   ApplyFreeSpace: nothing to do: the motion update already rules out every particle whose robot disk
//     collides (the particle form of the constraint; execution.remove_impossible_modes is refused for
//     this belief).
//   Localized: ParticleFilter::Converged.
// Labels: a cluster takes the label of the previous step's hypothesis it continues (MatchLabels), or a
// new one. Hysteresis: a cluster becomes a hypothesis at min_cluster_weight and stays one down to half
// of it, so that a cluster near the threshold does not come and go from step to step (each change in
// the number of hypotheses is a reason to replan).

#include <cstdint>
#include <vector>

#include "m3p/belief/belief.hpp"
#include "m3p/belief/particle_filter.hpp"

namespace m3p {

/// The clusters of at least params.min_cluster_weight (the hypotheses).
std::vector<ParticleCluster> Hypotheses(const std::vector<ParticleCluster>& clusters,
                                        const ParticleFilterParams& params);

/// The modes the planner acts on: one per hypothesis (Hypotheses), weights renormalised, mean and
/// covariance as clustered, the covariance plus the floor kernel's (a cluster of near-identical
/// particles is still a proper Gaussian for the rollouts' EKFs), labels = the clusters' ranks.
GaussianMixture ModesFromClusters(const std::vector<ParticleCluster>& clusters, const ParticleFilterParams& params);

/// The previous step's labels the modes of `next` continue (heaviest first, as ModesFromClusters orders
/// them): each, in order, takes the label of the not yet taken mode of `previous` whose mean is nearest
/// in position, when that is within max(gate_m, 3 sigma of the previous mode's position) and within
/// gate_rad in heading; -1 for a mode that continues none. Deterministic.
std::vector<int> MatchLabels(const GaussianMixture& previous, double gate_m, double gate_rad,
                             const GaussianMixture& next);

class ParticleBelief final : public Belief {
 public:
  /// The referenced models must outlive the belief. `rules`: the mixture's measurement rules.
  ParticleBelief(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                 double robot_radius_m, const ParticleFilterParams& params, const MeasurementUpdateParams& rules,
                 int max_iterations, int stable_iterations, std::uint64_t seed);

  const char* kind() const override { return "particles"; }
  BeliefGenerationStats Generate(const SenseFn& sense, const Executor& ex) override;
  /// InputError: a particle belief does not start from a given mixture.
  void StartFrom(const GaussianMixture& belief) override;
  const GaussianMixture& hypotheses() const override { return modes_; }
  bool Localized() const override { return converged_; }
  std::optional<std::size_t> particles() const override { return pf_.size(); }
  std::optional<std::size_t> kld_bound() const override { return kld_bound_; }
  void Move(const Control& u, const Executor& ex) override;
  void Bump(const Control& u, const BumpEvidence& evidence, const Executor& ex) override;
  void Observe(const std::vector<LandmarkObservation>& z, const Executor& ex) override;
  void ApplyFreeSpace(const FreeSpaceEvidence& /*evidence*/) override {}
  GaussianMixture TakeHypotheses() override { return std::move(modes_); }

  const ParticleFilter& filter() const { return pf_; }

 private:
  void Recluster();
  ParticleFilter pf_;
  MeasurementUpdateParams rules_;
  int max_iterations_, stable_iterations_;
  bool converged_ = false;
  std::size_t kld_bound_ = 0;
  int next_label_ = 0;
  GaussianMixture modes_;
};

}  // namespace m3p
