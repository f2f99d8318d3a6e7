#include "m3p/sim/truth_monitor.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

namespace m3p {

namespace {

constexpr double kChi2Dof3Q999 = 16.27;

bool HasLabel(const GaussianMixture& belief, int label) {
  for (const Mode& m : belief.modes())
    if (m.label == label) return true;
  return false;
}

}  // namespace

TruthMonitor::TruthMonitor(const UnicycleModel& motion, const LandmarkSensor& sensor,
                           const MeasurementUpdateParams& rules, const ExecutionParams& execution)
    : motion_(&motion), sensor_(&sensor), rules_(&rules), execution_(&execution) {}

bool TruthMonitor::Covers(const Mode& m, const Pose& truth) const {
  Pose d = truth - m.g.mean;
  d[2] = WrapAngle(d[2]);
  if (d.head<2>().norm() <= execution_->correct_position_m && std::abs(d[2]) <= execution_->correct_heading_rad)
    return true;
  return d.dot(m.g.cov.ldlt().solve(d)) <= kChi2Dof3Q999;
}

int TruthMonitor::CoveringLabel(const GaussianMixture& belief, const Pose& truth) const {
  int label = -1;
  double best = std::numeric_limits<double>::infinity();
  for (const Mode& m : belief.modes()) {
    if (!Covers(m, truth)) continue;
    Pose d = truth - m.g.mean;
    d[2] = WrapAngle(d[2]);
    const double q = d.dot(m.g.cov.ldlt().solve(d));
    if (q < best) {
      best = q;
      label = m.label;
    }
  }
  return label;
}

void TruthMonitor::Start(const GaussianMixture& hypotheses, const Pose& truth) {
  label_ = CoveringLabel(hypotheses, truth);
  if (label_ < 0) {
    lost_step_ = 0;
    cause_ = "initial_belief";
  }
}

void TruthMonitor::BeforeStep(const GaussianMixture& hypotheses, const Control& u, bool bumped,
                              const std::vector<LandmarkObservation>& z) {
  fit_ = MeasurementFit{};
  survived_bump_ = survived_update_ = true;
  if (!Tracking()) return;
  for (const Mode& m : hypotheses.modes()) {
    if (m.label != label_) continue;
    Gaussian g = m.g;
    if (!bumped) EkfPredict(*motion_, u, &g);
    fit_ = UpdateWithObservations(*sensor_, z, *rules_, &g, /*update_state=*/false);
  }
}

void TruthMonitor::AfterBump(const GaussianMixture& hypotheses) {
  survived_bump_ = label_ < 0 || HasLabel(hypotheses, label_);
}

void TruthMonitor::AfterObserve(const GaussianMixture& hypotheses) {
  survived_update_ = label_ < 0 || HasLabel(hypotheses, label_);
}

void TruthMonitor::AfterStep(const GaussianMixture& hypotheses, const Pose& truth, int step) {
  if (lost_step_ >= 0) return;
  const int now = CoveringLabel(hypotheses, truth);
  if (now < 0) {
    lost_step_ = step;
    if (!survived_bump_) {
      cause_ = "bump";
    } else if (!survived_update_) {
      cause_ = (fit_.n_unexpected + fit_.n_missed) > 0 ? "pruned_unexplained" : "pruned";
    } else if (!HasLabel(hypotheses, label_)) {
      cause_ = "impossible";
    } else {
      cause_ = "diverged";
    }
  }
  label_ = now;
}

}  // namespace m3p
