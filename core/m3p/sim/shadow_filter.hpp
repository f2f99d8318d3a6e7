#pragma once
// The shadow particle filter (issue 7): the particle-filter baseline run beside the mixture on exactly
// the controls and observations of a recovery, from the same moment (the first observation of the
// initial belief), without changing the episode. It is an EpisodeObserver that Recover() puts in front
// of the caller's observer when config.shadow_pf.enabled: every callback is forwarded unchanged, and
// OnSensorData feeds the filter (global initialisation on the first observation, then Predict with
// the executed control and Update with the observation, as the mixture gets them). Whether it has
// converged is checked after every update; its first convergence and its state at the end are
// compared with the true pose under the record's `correct` tolerances. Its compute (initialisation,
// updates, the clustering that convergence needs) is timed here, apart from the mixture's.

#include <cstdint>
#include <optional>

#include "m3p/belief/particle_filter.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

class ShadowParticleFilter final : public EpisodeObserver {
 public:
  /// `next` (may be null) receives every callback after the shadow has seen it. The references must
  /// outlive the shadow.
  ShadowParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* next);

  void OnInitialBelief(const GaussianMixture& belief, const Pose& true_pose) override;
  void OnReplan(const GaussianMixture& belief, const std::vector<int>& targets,
                const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice,
                const ReplanRecord& record) override;
  void OnStep(int step, const Pose& true_pose, const GaussianMixture& belief) override;
  void OnSensorData(int step, const Control* control, const std::vector<LandmarkObservation>& z) override;

  /// The record, with the filter's state at the end compared with `true_pose`.
  ShadowFilterRecord Finish(const Pose& true_pose) const;
  const ParticleFilter& filter() const { return pf_; }

 private:
  bool Within(const Pose& estimate, const Pose& truth) const;
  void CheckConvergence(const Pose& true_pose);

  const PlannerConfig* config_;
  const Executor* executor_;
  EpisodeObserver* next_;
  ParticleFilter pf_;
  bool initialized_ = false;
  bool converged_ = false;  // after the last update
  int steps_ = 0;           // executed steps of the data seen so far
  Pose estimate_ = Pose::Zero();
  ShadowFilterRecord rec_;
};

}  // namespace m3p
