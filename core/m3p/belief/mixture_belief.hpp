#pragma once
// The paper's belief behind the Belief seam (belief/belief.hpp): a Gaussian mixture, one EKF per mode.
//   Generate: Algorithm 1 (belief/initial_belief.hpp) at the standing robot.
//   Move: every mode's EKF prediction. Bump: GaussianMixture::ApplyBump.
//   Observe: eq. 2-3 and Algorithm 2 (GaussianMixture::Update). While the belief holds more than
//     `large_above_modes` modes (at the start of the step), its updates are iterated EKF updates with
//     Algorithm 1's iteration count: most of its modes are still lattice samples, far outside an EKF's
//     linear range.
//   ApplyFreeSpace: kConfigured is GmmParams::impossible_rule (RemoveImpossibleWith), kDisk
//     RemoveColliding.
// Labels are the mixture's own (Mode::label: Algorithm 1 numbers its samples; a merge keeps the
// heavier mode's label).

#include <cstdint>

#include "m3p/belief/belief.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

class MixtureBelief final : public Belief {
 public:
  /// The referenced models must outlive the belief.
  MixtureBelief(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                double robot_radius_m, const GmmParams& gmm, const InitialBeliefParams& initial, int large_above_modes,
                std::uint64_t seed);

  const char* kind() const override { return "gmm"; }
  BeliefGenerationStats Generate(const SenseFn& sense, const Executor& ex) override;
  void StartFrom(const GaussianMixture& belief) override { mixture_ = belief; }
  const GaussianMixture& hypotheses() const override { return mixture_; }
  bool Localized() const override { return mixture_.size() == 1; }
  void Move(const Control& u, const Executor& ex) override;
  void Bump(const Control& u, const BumpEvidence& evidence, const Executor& ex) override;
  void Observe(const std::vector<LandmarkObservation>& z, const Executor& ex) override;
  void ApplyFreeSpace(const FreeSpaceEvidence& evidence) override;
  GaussianMixture TakeHypotheses() override { return std::move(mixture_); }

 private:
  const CollisionMap* map_;
  const UnicycleModel* motion_;
  const LandmarkSensor* sensor_;
  double robot_radius_m_;
  GmmParams gmm_;
  GmmParams large_gmm_;  // gmm_ with Algorithm 1's iterated updates
  InitialBeliefParams initial_;
  int large_above_modes_;
  std::uint64_t seed_;
  bool large_step_ = false;  // the belief was large at the start of this step
  GaussianMixture mixture_;
};

}  // namespace m3p
