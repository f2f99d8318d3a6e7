#pragma once
// The evaluation of a recovery against the truth: an observer of the loop (sim/recovery.cpp) that the
// planner never sees. It follows the hypothesis that covers the true pose (within the `correct`
// tolerances of its mean, or inside its chi-square(3) 0.999 ellipsoid; the closest in Mahalanobis
// distance when several do) and records the first step after which none does, and how it was lost:
//   "initial_belief"      the generated belief has no hypothesis there;
//   "bump"                the bump measurement removed it (its prediction did not explain the contact);
//   "pruned_unexplained"  the measurement update removed it at a step where it could not explain the
//                         observation (an unexpected landmark or a certain one missed);
//   "pruned"              the measurement update removed it otherwise (or merged it away);
//   "impossible"          the free-space rule removed it;
//   "diverged"            it survives but no longer covers the truth.

#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p {

class TruthMonitor {
 public:
  /// The references must outlive the monitor.
  TruthMonitor(const UnicycleModel& motion, const LandmarkSensor& sensor, const MeasurementUpdateParams& rules,
               const ExecutionParams& execution);

  /// The generated belief at the truth.
  void Start(const GaussianMixture& hypotheses, const Pose& truth);
  /// Before the step's update: how the truth's hypothesis fits the coming data (u: the executed control,
  /// not applied when bumped).
  void BeforeStep(const GaussianMixture& hypotheses, const Control& u, bool bumped,
                  const std::vector<LandmarkObservation>& z);
  /// After the bump measurement, and after the observation update.
  void AfterBump(const GaussianMixture& hypotheses);
  void AfterObserve(const GaussianMixture& hypotheses);
  /// After the whole step (`step`: executed steps of the recovery).
  void AfterStep(const GaussianMixture& hypotheses, const Pose& truth, int step);

  int lost_step() const { return lost_step_; }  ///< -1: never lost
  const std::string& lost_cause() const { return cause_; }

 private:
  int CoveringLabel(const GaussianMixture& hypotheses, const Pose& truth) const;
  bool Covers(const Mode& m, const Pose& truth) const;
  bool Tracking() const { return label_ >= 0 && lost_step_ < 0; }

  const UnicycleModel* motion_;
  const LandmarkSensor* sensor_;
  const MeasurementUpdateParams* rules_;
  const ExecutionParams* execution_;
  int label_ = -1;
  int lost_step_ = -1;
  std::string cause_;
  MeasurementFit fit_;  // the truth's hypothesis against this step's data
  bool survived_bump_ = true, survived_update_ = true;
};

}  // namespace m3p
