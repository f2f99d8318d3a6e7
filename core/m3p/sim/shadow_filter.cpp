#include "m3p/sim/shadow_filter.hpp"

#include <chrono>

#include "m3p/belief/particle_belief.hpp"
#include "m3p/common/format.hpp"

namespace m3p {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

ShadowParticleFilter::ShadowParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                                           const Executor& executor, EpisodeObserver* next)
    : config_(&config), executor_(&executor), next_(next), pf_(MakeParticleFilter(world, config, seed)) {}

bool ShadowParticleFilter::Within(const Pose& estimate, const Pose& truth) const {
  const ExecutionParams& ep = config_->execution;
  return (Position(estimate) - Position(truth)).norm() <= ep.correct_position_m &&
         std::abs(WrapAngle(estimate[2] - truth[2])) <= ep.correct_heading_rad;
}

void ShadowParticleFilter::CheckConvergence(const Pose& true_pose) {
  if (rec_.localized || !converged_) return;
  rec_.localized = true;
  rec_.localized_step = steps_;
  rec_.correct = Within(estimate_, true_pose);
}

void ShadowParticleFilter::OnSensorData(int step, const Control* control, const std::vector<LandmarkObservation>& z) {
  const Clock::time_point t0 = Clock::now();
  if (!initialized_) {
    pf_.InitializeGlobal(*executor_);
    rec_.initial_particles = pf_.size();
    initialized_ = true;
  }
  if (control) pf_.Predict(*control, *executor_);
  pf_.Update(z, config_->gmm.measurement, *executor_);
  const std::vector<ParticleCluster> clusters = pf_.Clusters();
  converged_ = pf_.Converged();
  const double dt = Seconds(t0, Clock::now());
  (control ? rec_.step_compute_s : rec_.initial_compute_s) += dt;
  steps_ = step;
  ++rec_.updates;
  const std::vector<ParticleCluster> hypotheses = Hypotheses(clusters, config_->particle_filter);
  estimate_ = hypotheses.empty() ? pf_.Mean() : hypotheses.front().mean;
  rec_.particle_history.push_back(static_cast<int>(pf_.size()));
  rec_.kld_bound_history.push_back(static_cast<int>(pf_.KldBound(clusters)));
  rec_.cluster_history.push_back(static_cast<int>(hypotheses.size()));
  if (next_) next_->OnSensorData(step, control, z);
}

void ShadowParticleFilter::OnInitialBelief(const GaussianMixture& belief, const Pose& true_pose) {
  CheckConvergence(true_pose);
  if (next_) next_->OnInitialBelief(belief, true_pose);
}

void ShadowParticleFilter::OnReplan(const GaussianMixture& belief, const std::vector<int>& targets,
                                    const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice,
                                    const ReplanRecord& record) {
  if (next_) next_->OnReplan(belief, targets, candidates, choice, record);
}

void ShadowParticleFilter::OnStep(int step, const Pose& true_pose, const GaussianMixture& belief) {
  CheckConvergence(true_pose);
  if (next_) next_->OnStep(step, true_pose, belief);
}

ShadowFilterRecord ShadowParticleFilter::Finish(const Pose& true_pose) const {
  ShadowFilterRecord r = rec_;
  r.converged_at_end = converged_;
  r.final_estimate = estimate_;
  r.final_error_m = (Position(estimate_) - Position(true_pose)).norm();
  r.final_error_rad = std::abs(WrapAngle(estimate_[2] - true_pose[2]));
  r.correct_at_end = converged_ && Within(estimate_, true_pose);
  r.clusters_at_end = r.cluster_history.empty() ? 0 : r.cluster_history.back();
  return r;
}

}  // namespace m3p
