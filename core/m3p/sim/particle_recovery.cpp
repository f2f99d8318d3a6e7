#include "m3p/sim/particle_recovery.hpp"

#include <chrono>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Does any mode, propagated noise-free along controls[k, k + horizon), collide? (Recover's rule.)
bool LookaheadCollision(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t k, int horizon,
                        const Models& models) {
  const std::size_t end = std::min(controls.size(), k + static_cast<std::size_t>(horizon));
  for (const Mode& m : belief.modes()) {
    Pose x = m.g.mean;
    for (std::size_t s = k; s < end; ++s) {
      x = models.motion->Propagate(x, controls[s]);
      if (!models.IsFree(x)) return true;
    }
  }
  return false;
}

// One replan on `modes` (Algorithm 3, lines 3-4), timed and recorded as Recover records it. Returns
// false when no candidate was found.
bool Replan(const MultiModalPlanner& planner, const GaussianMixture& modes, int step, const std::string& reason,
            PlanningContext* ctx, RecoveryRecord* rec, EpisodeObserver* observer, double* planning_s,
            CandidatePolicy* policy) {
  ReplanRecord r;
  r.step = step;
  r.reason = reason;
  r.modes_before = static_cast<int>(modes.size());
  ctx->replan_index = static_cast<int>(rec->replans.size());
  const Clock::time_point t0 = Clock::now();
  const std::vector<int> targets = planner.SelectTargets(modes, *ctx);
  const Clock::time_point t1 = Clock::now();
  // Candidates and rollouts pipelined, as Recover plans them (the same result as the two phases).
  PlanResult planned = planner.PlanAndChoose(modes, targets, *ctx);
  const Clock::time_point t3 = Clock::now();
  std::vector<CandidatePolicy> candidates = std::move(planned.candidates);
  const PolicyChoice choice = std::move(planned.choice);
  r.targets_s = Seconds(t0, t1);
  r.candidates_s = planned.candidates_work_s;
  r.rollouts_s = planned.rollouts_work_s;
  r.pipeline_s = Seconds(t1, t3);
  r.span_s = planned.span_s;
  r.compute_s = Seconds(t0, t3);
  *planning_s += r.compute_s;
  for (const Mode& m : modes.modes()) r.mode_labels.push_back(m.label);
  r.targets = targets;
  RecordCandidates(candidates, choice, &r, rec);
  if (observer) observer->OnReplan(modes, targets, candidates, choice, r);
  rec->replans.push_back(r);
  if (choice.best < 0) return false;
  *policy = std::move(candidates[choice.best]);
  return true;
}

}  // namespace

ParticleFilter MakeParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed) {
  return ParticleFilter(world.map(), world.motion(), world.sensor(), world.scenario().robot_radius_m,
                        config.particle_filter, seed);
}

std::vector<ParticleCluster> Hypotheses(const std::vector<ParticleCluster>& clusters,
                                        const ParticleFilterParams& params) {
  std::vector<ParticleCluster> out;
  for (const ParticleCluster& c : clusters)
    if (c.weight >= params.min_cluster_weight) out.push_back(c);
  return out;
}

GaussianMixture ModesFromClusters(const std::vector<ParticleCluster>& clusters, const ParticleFilterParams& params) {
  std::vector<Mode> modes;
  Mat3 floor = Mat3::Zero();
  floor.diagonal() << params.kernel.sigma_m * params.kernel.sigma_m, params.kernel.sigma_m * params.kernel.sigma_m,
      params.kernel.sigma_rad * params.kernel.sigma_rad;
  const std::vector<ParticleCluster> hypotheses = Hypotheses(clusters, params);
  for (std::size_t i = 0; i < hypotheses.size(); ++i) {
    Mode m;
    m.g.mean = hypotheses[i].mean;
    m.g.cov = hypotheses[i].cov + floor;
    Symmetrize(&m.g.cov);
    m.weight = hypotheses[i].weight;
    m.label = static_cast<int>(i);
    modes.push_back(m);
  }
  return GaussianMixture(std::move(modes));  // normalises the weights
}

RecoveryRecord RecoverOnParticles(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                                  const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                                  GaussianMixture* final_belief) {
  const Clock::time_point t_episode = Clock::now();
  const Models models = world.models();
  const MeasurementUpdateParams& rules = config.gmm.measurement;
  const ParticleFilterParams& pp = config.particle_filter;

  Pose& truth = robot->truth;
  RecoveryStart start = StartRecovery(world, config, seed, executor, truth);
  RecoveryRecord& rec = start.record;
  rec.belief = "particles";
  const std::unique_ptr<MultiModalPlanner> planner = std::move(start.planner);
  const std::unique_ptr<PathPostProcessor> post = std::move(start.post);

  // The initial belief, with the robot standing at the kidnap pose (see the header).
  ParticleFilter pf = MakeParticleFilter(world, config, seed);
  std::vector<LandmarkObservation> z;
  Clock::time_point t0 = Clock::now();
  pf.InitializeGlobal(executor);
  rec.initial_samples = pf.size();
  std::vector<ParticleCluster> clusters;
  bool converged = false;
  int stable = 0, last_count = -1;
  const InitialBeliefParams& ib = config.initial_belief;
  while (rec.initial_iterations < ib.max_iterations) {
    Rng rng(seed, StreamPurpose::kInitialSensing,
            {static_cast<std::uint64_t>(robot->step), static_cast<std::uint64_t>(rec.initial_iterations)});
    world.sensor().ObserveNoisy(truth, rng, &z);
    if (observer) observer->OnSensorData(0, nullptr, z);
    pf.Update(z, rules, executor);
    ++rec.initial_iterations;
    clusters = pf.Clusters();
    converged = pf.Converged();
    const int count = static_cast<int>(Hypotheses(clusters, pp).size());
    stable = count == last_count ? stable + 1 : 1;
    last_count = count;
    if (converged || stable >= ib.stable_iterations) break;
  }
  rec.belief_generation_s = Seconds(t0, Clock::now());
  GaussianMixture modes = ModesFromClusters(clusters, pp);
  rec.initial_modes = static_cast<int>(modes.size());
  for (const Mode& m : modes.modes()) rec.initial_mode_means.push_back(m.g.mean);
  rec.mode_history.push_back(static_cast<int>(modes.size()));
  rec.particle_history.push_back(static_cast<int>(pf.size()));
  if (observer) observer->OnInitialBelief(modes, truth);

  PlanningContext ctx;
  ctx.models = models;
  ctx.graph = &world.graph();
  ctx.gmm = &config.gmm;
  ctx.post_processor = post.get();
  ctx.executor = &executor;
  ctx.seed = seed;

  const ExecutionParams& ep = config.execution;
  CandidatePolicy policy;
  bool have_policy = false;
  std::size_t k = 0;
  std::string reason = "initial";
  int step = 0;
  int last_replan_step = 0;
  double planning_s = rec.belief_generation_s;

  for (;;) {
    if (converged) {
      rec.termination = "localized";
      break;
    }
    if (modes.empty()) {  // cannot happen (an empty filter re-initialises), kept as Recover's rule
      rec.termination = "empty_belief";
      break;
    }
    if (step >= max_steps) {
      rec.termination = "step_limit";
      break;
    }
    if (!have_policy) {
      if (!Replan(*planner, modes, step, reason, &ctx, &rec, observer, &planning_s, &policy)) {
        rec.termination = "no_candidates";
        break;
      }
      have_policy = true;
      k = 0;
      last_replan_step = step;
    }

    // Execute one control on the true robot (Algorithm 3, line 6), as Recover does.
    const Control u = policy.controls[k++];
    const StepOutcome outcome = ExecuteOnTrueRobot(world, seed, u, robot, &rec, &z, config.execution.bump_sensing);
    ++step;
    if (outcome == StepOutcome::kCollided) {
      rec.termination = "collision";
      rec.mode_history.push_back(static_cast<int>(modes.size()));
      rec.particle_history.push_back(static_cast<int>(pf.size()));
      break;
    }
    const bool bumped = outcome == StepOutcome::kBumped;
    // A bump: the robot did not move. The particle filter takes it as a step without motion (it does
    // not use the contact itself as a measurement; the mixture does, GaussianMixture::ApplyBump).
    if (observer) observer->OnSensorData(step, bumped ? nullptr : &u, z);
    const std::size_t before = modes.size();
    t0 = Clock::now();
    if (!bumped) pf.Predict(u, executor);
    pf.Update(z, rules, executor);
    clusters = pf.Clusters();
    converged = pf.Converged();
    rec.belief_update_s += Seconds(t0, Clock::now());
    modes = ModesFromClusters(clusters, pp);
    rec.mode_history.push_back(static_cast<int>(modes.size()));
    rec.particle_history.push_back(static_cast<int>(pf.size()));
    if (observer) observer->OnStep(robot->step, truth, modes);

    // Algorithm 3, line 7, with the hypotheses' count for the number of modes (and after a bump: the
    // policy in hand drives on into the obstacle).
    if (bumped) {
      have_policy = false;
      reason = "bump";
    } else if (modes.size() != before) {
      have_policy = false;
      reason = "modes_changed";
    } else if (k >= policy.controls.size()) {
      have_policy = false;
      reason = "policy_done";
    } else if (step - last_replan_step >= ep.min_steps_between_lookahead_replans &&
               LookaheadCollision(modes, policy.controls, k, ep.lookahead_steps, models)) {
      have_policy = false;
      reason = "lookahead_collision";
    }
  }

  rec.steps = step;
  rec.planning_compute_s = planning_s;
  rec.localized = converged;
  rec.final_true_pose = truth;
  FinishVerdict(modes, truth, ep, &rec);
  rec.wall_s = Seconds(t_episode, Clock::now());
  if (final_belief) *final_belief = std::move(modes);
  return rec;
}

}  // namespace m3p
