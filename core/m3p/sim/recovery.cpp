#include "m3p/sim/recovery.hpp"

#include <chrono>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Does any mode, propagated noise-free along controls[k, k + horizon), collide?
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

}  // namespace

std::unique_ptr<MultiModalPlanner> MakeMultiModalPlanner(const PlannerConfig& config) {
  if (config.planner == "nbm3p") return std::make_unique<Nbm3pPlanner>(config.nbm3p);
  if (config.planner == "random") return std::make_unique<RandomPolicyPlanner>(config.nbm3p);
  throw InputError("planner configuration", "planner", "expected nbm3p or random, got '" + config.planner + "'");
}

namespace {

CollisionMap::Options MapOptions(const Scenario& scenario, const PlannerConfig& config) {
  return CollisionMap::Options{0.5, std::max(1.5, scenario.robot_radius_m + config.nbm3p.rrt.clearance_m + 0.5)};
}

// The world, once its setup footprint under this configuration is known to fit common/limits.hpp (the
// scenario's loader checked it with the default configuration).
const World& CheckedWorld(const Scenario& scenario, const PlannerConfig& config) {
  const CollisionMap::Options map = MapOptions(scenario, config);
  FootprintParams footprint;
  footprint.collision_cell_m = map.cell_m;
  footprint.collision_max_radius_m = map.max_radius_m;
  footprint.landmark_margin_m = config.gmm.measurement.margin_max_m;
  footprint.lattice_spacing_m = config.initial_belief.spacing_m;
  footprint.lattice_heading_step_rad = config.initial_belief.heading_step_rad;
  CheckSetupFootprint(scenario, footprint);
  return scenario.world;
}

}  // namespace

RecoveryWorld::RecoveryWorld(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed)
    : scenario_(&scenario),
      map_(CheckedWorld(scenario, config), MapOptions(scenario, config)),
      motion_(scenario.motion),
      sensor_(scenario.landmarks, scenario.sensor, map_, config.gmm.measurement.margin_max_m),
      graph_(SampleRoadmapNodes(map_, scenario.robot_radius_m, config.roadmap, seed), sensor_, config.uniqueness) {}

RecoveryRecord RunRecovery(const Scenario& scenario, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer) {
  const RecoveryWorld world(scenario, config, seed);
  return RunRecovery(world, config, seed, executor, observer);
}

RecoveryRecord RunRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                           const Executor& executor, EpisodeObserver* observer) {
  const Scenario& sc = world.scenario();
  if (!sc.kidnap) throw InputError(sc.source, "kidnap", "a kidnap pose is required for a recovery run");
  RobotState robot{*sc.kidnap, 0};
  return Recover(world, config, seed, executor, observer, &robot, config.execution.max_steps);
}

RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief) {
  const Clock::time_point t_episode = Clock::now();
  const Scenario& sc = world.scenario();
  const Models models = world.models();
  const double dt = world.motion().params().dt_s;

  RecoveryRecord rec;
  rec.scenario = sc.name;
  rec.planner = config.planner;
  rec.seed = seed;
  rec.threads = executor.NumThreads();
  rec.uniqueness_nodes = static_cast<int>(world.graph().size());
  rec.uniqueness_edges = static_cast<int>(world.graph().num_edges());
  Pose& truth = robot->truth;
  rec.kidnap_pose = truth;

  const std::unique_ptr<MultiModalPlanner> planner = MakeMultiModalPlanner(config);
  const std::unique_ptr<PathPostProcessor> post =
      MakePathPostProcessor(config.path_post_processor, world.map(), config.ceres);
  ResolveControlsKind(config.nbm3p.controls, post.get());  // throws InputError for an unknown name
  if (const std::string bad = config.nbm3p.tracking.Invalid(); !bad.empty())
    throw InputError("planner configuration", "tracking." + bad.substr(0, bad.find(':')),
                     bad.substr(bad.find(':') + 2));

  // Algorithm 1, with the robot standing at the kidnap pose.
  const SenseFn sense = [&](int iteration, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing,
            {static_cast<std::uint64_t>(robot->step), static_cast<std::uint64_t>(iteration)});
    world.sensor().ObserveNoisy(truth, rng, z);
  };
  Clock::time_point t0 = Clock::now();
  InitialBeliefResult initial = GenerateInitialBelief(world.map(), sc.robot_radius_m, world.sensor(), world.motion(),
                                                      config.gmm, config.initial_belief, seed, sense, executor);
  rec.belief_generation_s = Seconds(t0, Clock::now());
  rec.initial_samples = initial.samples;
  rec.initial_prefilter_survivors = initial.prefilter_survivors;
  rec.initial_iterations = initial.iterations;
  GaussianMixture belief = std::move(initial.belief);
  rec.initial_modes = static_cast<int>(belief.size());
  for (const Mode& m : belief.modes()) rec.initial_mode_means.push_back(m.g.mean);
  rec.mode_history.push_back(static_cast<int>(belief.size()));
  if (observer) observer->OnInitialBelief(belief, truth);

  PlanningContext ctx;
  ctx.models = models;
  ctx.graph = &world.graph();
  ctx.gmm = &config.gmm;
  ctx.post_processor = post.get();
  ctx.executor = &executor;
  ctx.seed = seed;

  const ExecutionParams& ep = config.execution;
  std::vector<LandmarkObservation> z;
  CandidatePolicy policy;
  bool have_policy = false;
  std::size_t k = 0;
  std::string reason = "initial";
  int step = 0;
  int last_replan_step = 0;
  double planning_s = rec.belief_generation_s;

  for (;;) {
    if (belief.empty()) {
      rec.termination = "empty_belief";
      break;
    }
    if (belief.size() == 1) {
      rec.termination = "localized";
      break;
    }
    if (step >= max_steps) {
      rec.termination = "step_limit";
      break;
    }
    if (!have_policy) {
      ReplanRecord r;
      r.step = step;
      r.reason = reason;
      r.modes_before = static_cast<int>(belief.size());
      ctx.replan_index = static_cast<int>(rec.replans.size());
      t0 = Clock::now();
      const std::vector<int> targets = planner->SelectTargets(belief, ctx);
      const Clock::time_point t1 = Clock::now();
      // Candidates and rollouts as one pipelined step (no barrier between them).
      PlanResult planned = planner->PlanAndChoose(belief, targets, ctx);
      const Clock::time_point t2 = Clock::now();
      std::vector<CandidatePolicy>& candidates = planned.candidates;
      const PolicyChoice& choice = planned.choice;
      r.targets_s = Seconds(t0, t1);
      r.candidates_s = planned.candidates_work_s;
      r.rollouts_s = planned.rollouts_work_s;
      r.pipeline_s = Seconds(t1, t2);
      r.span_s = planned.span_s;
      r.compute_s = Seconds(t0, t2);
      planning_s += r.compute_s;
      for (const Mode& m : belief.modes()) r.mode_labels.push_back(m.label);
      r.targets = targets;
      for (const CandidatePolicy& c : candidates) {
        r.candidate_labels.push_back(c.source_label);
        r.candidate_paths.push_back(c.refinement);
        r.candidate_controls.push_back(c.controls_kind);
        r.refinements += c.refinement.attempted ? 1 : 0;
        r.refinements_rejected += c.refinement.rejected ? 1 : 0;
        r.tracking_fallbacks += c.tracking_fallback ? 1 : 0;
        if (c.refinement.attempted) r.refine_s += c.refinement.solve_s;
      }
      rec.refinements += r.refinements;
      rec.refinements_rejected += r.refinements_rejected;
      rec.tracking_fallbacks += r.tracking_fallbacks;
      rec.refine_s += r.refine_s;
      r.candidates = static_cast<int>(candidates.size());
      r.chosen = choice.best;
      r.scores = choice.scores;
      if (choice.best >= 0) {
        r.chosen_source_label = candidates[choice.best].source_label;
        r.chosen_steps = static_cast<int>(candidates[choice.best].controls.size());
        r.best_score = choice.scores.empty() ? 0.0 : choice.scores[choice.best];
      }
      if (observer) observer->OnReplan(belief, targets, candidates, choice, r);
      rec.replans.push_back(r);
      if (choice.best < 0) {
        rec.termination = "no_candidates";
        break;
      }
      policy = std::move(candidates[choice.best]);
      have_policy = true;
      k = 0;
      last_replan_step = step;
    }

    // Execute one control on the true robot (Algorithm 3, line 6).
    const Control u = policy.controls[k++];
    Rng rng(seed, StreamPurpose::kExecution, {static_cast<std::uint64_t>(robot->step)});
    const Pose before_step = truth;
    truth = world.motion().Propagate(truth, u, world.motion().SampleNoise(u, rng));
    rec.distance_m += (Position(truth) - Position(before_step)).norm();
    ++step;
    ++robot->step;
    if (!models.IsFree(truth)) {
      rec.collided = true;
      rec.termination = "collision";
      rec.mode_history.push_back(static_cast<int>(belief.size()));
      break;
    }
    world.sensor().ObserveNoisy(truth, rng, &z);
    const std::size_t before = belief.size();
    belief.Predict(world.motion(), u, executor);
    belief.Update(world.sensor(), z, config.gmm, dt, executor);
    if (ep.remove_impossible_modes) belief.RemoveImpossible(world.map());
    rec.mode_history.push_back(static_cast<int>(belief.size()));
    if (observer) observer->OnStep(robot->step, truth, belief);

    // Algorithm 3, line 7: replan on a change in the number of modes or a foreseen violation.
    if (belief.size() != before) {
      have_policy = false;
      reason = "modes_changed";
    } else if (k >= policy.controls.size()) {
      have_policy = false;
      reason = "policy_done";
    } else if (step - last_replan_step >= ep.min_steps_between_lookahead_replans &&
               LookaheadCollision(belief, policy.controls, k, ep.lookahead_steps, models)) {
      have_policy = false;
      reason = "lookahead_collision";
    }
  }

  rec.steps = step;
  rec.planning_compute_s = planning_s;
  rec.localized = belief.size() == 1;
  rec.final_true_pose = truth;
  if (!belief.empty()) {
    rec.final_estimate = belief[belief.MostLikely()].g.mean;
    rec.final_error_m = (Position(rec.final_estimate) - Position(truth)).norm();
    rec.final_error_rad = std::abs(WrapAngle(rec.final_estimate[2] - truth[2]));
  }
  rec.correct = rec.localized && !rec.collided && rec.final_error_m <= ep.correct_position_m &&
                rec.final_error_rad <= ep.correct_heading_rad;
  rec.wall_s = Seconds(t_episode, Clock::now());
  if (final_belief) *final_belief = std::move(belief);
  return rec;
}

}  // namespace m3p
