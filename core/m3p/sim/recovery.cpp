#include "m3p/sim/recovery.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include <optional>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/sim/oracle_bound.hpp"
#include "m3p/sim/registry.hpp"
#include "m3p/sim/replan_trigger.hpp"
#include "m3p/sim/shadow_filter.hpp"
#include "m3p/sim/truth_monitor.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;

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

ParticleFilter MakeParticleFilter(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed) {
  return ParticleFilter(world.map(), world.motion(), world.sensor(), world.scenario().robot_radius_m,
                        config.particle_filter, seed);
}

StepOutcome ExecuteOnTrueRobot(const RecoveryWorld& world, std::uint64_t seed, const Control& u, RobotState* robot,
                               RecoveryRecord* record, std::vector<LandmarkObservation>* z, bool bump_sensing) {
  Rng rng(seed, StreamPurpose::kExecution, {static_cast<std::uint64_t>(robot->step)});
  const Pose before = robot->truth;
  const Pose after = world.motion().Propagate(robot->truth, u, world.motion().SampleNoise(u, rng));
  ++robot->step;
  if (!world.models().IsFree(after)) {
    if (!bump_sensing) {
      robot->truth = after;
      record->distance_m += (Position(after) - Position(before)).norm();
      record->collided = true;
      return StepOutcome::kCollided;
    }
    ++record->bumps;
    world.sensor().ObserveNoisy(robot->truth, rng, z);
    return StepOutcome::kBumped;
  }
  robot->truth = after;
  record->distance_m += (Position(after) - Position(before)).norm();
  world.sensor().ObserveNoisy(robot->truth, rng, z);
  return StepOutcome::kMoved;
}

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

namespace {

// Does any hypothesis (but those in `skip`, sorted labels), propagated noise-free along
// controls[k, k + horizon), collide?
bool LookaheadCollision(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t k, int horizon,
                        const Models& models, const std::vector<int>* skip) {
  const std::size_t end = std::min(controls.size(), k + static_cast<std::size_t>(horizon));
  for (const Mode& m : belief.modes()) {
    if (skip && std::binary_search(skip->begin(), skip->end(), m.label)) continue;
    Pose x = m.g.mean;
    for (std::size_t s = k; s < end; ++s) {
      x = models.motion->Propagate(x, controls[s]);
      if (!models.IsFree(x)) return true;
    }
  }
  return false;
}

// The observed IDs as a sorted list (an exploratory motion is re-decided when they change).
std::vector<int> ObservedIds(const std::vector<LandmarkObservation>& z) {
  std::vector<int> ids;
  for (const LandmarkObservation& o : z) ids.push_back(o.id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

// The candidates and the choice of one decision into its record (labels, paths, controls, Ceres
// refinement counts, which are also summed into the recovery's record, scores and the chosen candidate).
void RecordCandidates(const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice, ReplanRecord* replan,
                      RecoveryRecord* recovery) {
  ReplanRecord& r = *replan;
  for (const CandidatePolicy& c : candidates) {
    r.candidate_labels.push_back(c.source_label);
    r.candidate_paths.push_back(c.refinement);
    r.candidate_controls.push_back(c.controls_kind);
    r.refinements += c.refinement.attempted ? 1 : 0;
    r.refinements_rejected += c.refinement.rejected ? 1 : 0;
    r.tracking_fallbacks += c.tracking_fallback ? 1 : 0;
    if (c.refinement.attempted) r.refine_s += c.refinement.solve_s;
  }
  recovery->refinements += r.refinements;
  recovery->refinements_rejected += r.refinements_rejected;
  recovery->tracking_fallbacks += r.tracking_fallbacks;
  recovery->refine_s += r.refine_s;
  r.candidates = static_cast<int>(candidates.size());
  r.chosen = choice.best;
  r.scores = choice.scores;
  r.risks = choice.risk;
  r.informative = choice.informative;
  if (choice.best >= 0) {
    r.chosen_source_label = candidates[choice.best].source_label;
    r.chosen_steps = static_cast<int>(candidates[choice.best].controls.size());
    r.best_score = choice.scores.empty() ? 0.0 : choice.scores[choice.best];
    r.chosen_risk = choice.risk.empty() ? 0.0 : choice.risk[choice.best];
    r.chosen_information = choice.information.empty() ? 0.0 : choice.information[choice.best];
  }
}

// The verdict every recovery ends with: the final estimate (the heaviest hypothesis' mean, when there
// is one), its error against the true pose, correct (localized, no collision, within the execution's
// tolerances) and wrong_localization (localized, no collision, not correct).
void FinishVerdict(const GaussianMixture& belief, const Pose& truth, const ExecutionParams& ep,
                   RecoveryRecord* record) {
  RecoveryRecord& rec = *record;
  rec.final_true_pose = truth;
  if (!belief.empty()) {
    rec.final_estimate = belief[belief.MostLikely()].g.mean;
    rec.final_error_m = (Position(rec.final_estimate) - Position(truth)).norm();
    rec.final_error_rad = std::abs(WrapAngle(rec.final_estimate[2] - truth[2]));
  }
  rec.correct = rec.localized && !rec.collided && rec.final_error_m <= ep.correct_position_m &&
                rec.final_error_rad <= ep.correct_heading_rad;
  rec.wrong_localization = rec.localized && !rec.collided && !rec.correct;
}

// The configured planner and belief from the registry, and the checks of the configuration that only
// these parts can make (a bad controls kind, tracking parameters, rollout settings).
struct RecoveryParts {
  std::unique_ptr<RecoveryPlanner> planner;
  std::unique_ptr<Belief> belief;
  std::unique_ptr<PathPostProcessor> post;
};
RecoveryParts MakeParts(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed) {
  const PlannerRegistration* planner = FindRegisteredPlanner(config.planner);
  if (!planner)
    throw InputError("planner configuration", "planner", "expected a registered planner, got '" + config.planner + "'");
  const BeliefRegistration* belief = FindRegisteredBelief(config.belief);
  if (!belief)
    throw InputError("planner configuration", "belief", "expected a registered belief, got '" + config.belief + "'");
  RecoveryParts parts;
  parts.planner = planner->make(config);
  parts.post = MakePathPostProcessor(config.path_post_processor, world.map(), config.ceres);
  ResolveControlsKind(config.nbm3p.controls, parts.post.get());  // throws InputError for an unknown name
  if (const std::string bad = config.nbm3p.tracking.Invalid(); !bad.empty())
    throw InputError("planner configuration", "tracking." + bad.substr(0, bad.find(':')),
                     bad.substr(bad.find(':') + 2));
  parts.belief = belief->make(world, config, seed);
  return parts;
}

// Records the hypotheses' (and particles') count after a step.
void RecordCounts(const Belief& belief, RecoveryRecord* rec) {
  rec->mode_history.push_back(static_cast<int>(belief.size()));
  if (const auto n = belief.particles()) rec->particle_history.push_back(static_cast<int>(*n));
  if (const auto k = belief.kld_bound()) rec->kld_bound_history.push_back(static_cast<int>(*k));
}

}  // namespace

PlannerConfig EffectiveConfig(const Scenario& scenario, const PlannerConfig& config) {
  PlannerConfig effective = config;
  effective.execution.bump_sensing = scenario.robot_bumper && config.execution.bumper;
  return effective;
}

RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& given_config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief, const GaussianMixture* start_belief,
                       const RecoveryPlanner* planner_override) {
  const Clock::time_point t_episode = Clock::now();
  const PlannerConfig config = EffectiveConfig(world.scenario(), given_config);
  RecoveryParts parts = MakeParts(world, config, seed);
  const RecoveryPlanner& planner = planner_override ? *planner_override : *parts.planner;
  Belief& belief = *parts.belief;
  if (start_belief) belief.StartFrom(*start_belief);  // InputError where the belief cannot
  std::optional<ShadowParticleFilter> shadow;
  if (config.shadow_pf.enabled) {
    shadow.emplace(world, config, seed, executor, observer);
    observer = &*shadow;
  }
  const Models models = world.models();
  const Scenario& sc = world.scenario();
  const ExecutionParams& ep = config.execution;
  const ExplorationParams& xp = config.exploration;
  Pose& truth = robot->truth;

  RecoveryRecord rec;
  rec.scenario = sc.name;
  rec.planner = config.planner;
  rec.bumper = ep.bump_sensing;
  rec.belief = config.belief;
  rec.seed = seed;
  rec.threads = executor.NumThreads();
  rec.uniqueness_nodes = static_cast<int>(world.graph().size());
  rec.uniqueness_edges = static_cast<int>(world.graph().num_edges());
  rec.kidnap_pose = truth;

  // The belief is generated with the robot standing at the kidnap pose.
  const SenseFn sense = [&](int iteration, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing,
            {static_cast<std::uint64_t>(robot->step), static_cast<std::uint64_t>(iteration)});
    world.sensor().ObserveNoisy(truth, rng, z);
    if (observer) observer->OnSensorData(0, nullptr, *z);
  };
  Clock::time_point t0 = Clock::now();
  if (!start_belief) {
    trace::Span span("belief.generate");
    const BeliefGenerationStats generated = belief.Generate(sense, executor);
    rec.initial_samples = generated.samples;
    rec.initial_prefilter_survivors = generated.prefilter_survivors;
    rec.initial_iterations = generated.iterations;
  }
  rec.belief_generation_s = Seconds(t0, Clock::now());
  rec.initial_modes = static_cast<int>(belief.size());
  for (const Mode& m : belief.hypotheses().modes()) rec.initial_mode_means.push_back(m.g.mean);
  RecordCounts(belief, &rec);
  if (observer) observer->OnInitialBelief(belief.hypotheses(), truth);
  TruthMonitor monitor(world.motion(), world.sensor(), config.gmm.measurement, ep);
  monitor.Start(belief.hypotheses(), truth);
  // The optimal bound from Algorithm 1's modes and the truth: evaluation, like the monitor (no planner reads it).
  if (config.oracle.enabled) {
    trace::Span span("oracle.bound");
    RecordOracle(models, config, belief.hypotheses(), truth, &rec);
  }
  // The bound's witness (the `oracle` planner) is the one planner told the truth.
  const auto* truth_informed = dynamic_cast<const TruthInformedPlanner*>(&planner);

  PlanningContext ctx;
  ctx.models = models;
  ctx.graph = &world.graph();
  ctx.gmm = &config.gmm;
  ctx.post_processor = parts.post.get();
  ctx.executor = &executor;
  ctx.seed = seed;
  std::vector<std::pair<int, int>> visited;  // (label, node): targets reached without progress
  ctx.visited_targets = &visited;

  BumpEvidence bump;
  bump.robot_radius_m = sc.robot_radius_m;
  bump.tolerance_sigmas = ep.bump_tolerance_sigmas;
  bump.min_tolerance_m = ep.bump_tolerance_min_m;
  bump.max_tolerance_m = 0.5;
  bump.contact_update = ep.bump_contact_update;

  std::vector<LandmarkObservation> z;
  DecisionState state;
  CandidatePolicy policy;
  bool have_policy = false;
  bool exploring = false;         // the policy in hand is an exploratory motion
  std::vector<int> accepted;      // labels whose foreseen collision the policy accepted (sorted)
  std::vector<int> observed_ids;  // IDs seen when the exploratory motion was chosen
  int policy_modes = 0;           // hypotheses when the policy was chosen
  std::vector<int> policy_labels;  // ... their labels (sorted)
  std::size_t alive = 0;           // ... how many are alive
  auto count_alive = [&] {
    std::size_t n = 0;
    for (const Mode& m : belief.hypotheses().modes())
      n += std::binary_search(policy_labels.begin(), policy_labels.end(), m.label) ? 1 : 0;
    return n;
  };
  std::size_t k = 0;
  std::string reason = "initial";
  int step = 0;
  int last_replan_step = 0;
  double planning_s = rec.belief_generation_s;
  double survive = 1.0;  // prod (1 - accepted risk)

  // The policy's (hypothesis, target) reached or bumped without progress: not chosen again for it.
  auto mark_visited = [&] {
    if (policy.source_label < 0 || policy.target_node < 0) return;
    const std::pair<int, int> key(policy.source_label, policy.target_node);
    const auto at = std::lower_bound(visited.begin(), visited.end(), key);
    if (at == visited.end() || *at != key) visited.insert(at, key);
  };

  for (;;) {
    if (belief.empty()) {
      rec.termination = "empty_belief";
      break;
    }
    if (belief.Localized()) {
      rec.termination = "localized";
      break;
    }
    if (step >= max_steps) {
      rec.termination = "step_limit";
      break;
    }
    if (!have_policy) {
      if ((ep.max_replans > 0 && static_cast<int>(rec.replans.size()) >= ep.max_replans) ||
          (ep.max_planning_s > 0.0 && planning_s >= ep.max_planning_s)) {
        rec.termination = "compute_budget";
        break;
      }
      // Algorithm 3, lines 3-4: the planner's decision on the belief.
      ctx.replan_index = static_cast<int>(rec.replans.size());
      state.step = step;
      t0 = Clock::now();
      trace::Span replan_span("replan");
      replan_span.Arg("replan", ctx.replan_index).Arg("step", step).Arg("modes", static_cast<long long>(belief.size()));
      Decision d = truth_informed ? truth_informed->DecideKnowingTruth(belief, ctx, state, truth)
                                  : planner.Decide(belief, ctx, state);
      ReplanRecord r = std::move(d.record);
      r.compute_s = Seconds(t0, Clock::now());
      planning_s += r.compute_s;
      r.step = step;
      r.reason = reason;
      r.modes_before = static_cast<int>(belief.size());
      for (const Mode& m : belief.hypotheses().modes()) r.mode_labels.push_back(m.label);
      r.targets = d.targets;
      if (d.required_risk) rec.required_risk = *d.required_risk;
      if (!d.ended_before_choice) {
        RecordCandidates(d.candidates, d.choice, &r, &rec);
        if (observer) observer->OnReplan(belief.hypotheses(), d.targets, d.candidates, d.choice, r);
      }
      rec.replans.push_back(r);
      if (d.verdict == Verdict::kUnsolvable) {
        rec.termination = "unsolvable";
        rec.unsolvable_reason = d.unsolvable_reason;
        break;
      }
      if (d.verdict == Verdict::kNoCandidates) {
        rec.termination = "no_candidates";
        break;
      }
      accepted = std::move(d.accepted);
      survive *= 1.0 - r.chosen_risk;
      exploring = d.exploratory;
      if (exploring) {
        ++rec.exploration_motions;
        state.exploration_motions = rec.exploration_motions;
        state.uninformative_motions = d.uninformative ? state.uninformative_motions + 1 : 0;
        observed_ids = ObservedIds(z);
      }
      policy = std::move(d.candidates[d.choice.best]);
      have_policy = true;
      policy_modes = static_cast<int>(belief.size());
      policy_labels = r.mode_labels;
      std::sort(policy_labels.begin(), policy_labels.end());
      alive = policy_labels.size();
      k = 0;
      last_replan_step = step;
    }

    // Execute one control on the true robot (Algorithm 3, line 6).
    const Control u = policy.controls[k++];
    const StepOutcome outcome = ExecuteOnTrueRobot(world, seed, u, robot, &rec, &z, ep.bump_sensing);
    ++step;
    if (exploring) ++rec.exploration_steps;
    if (outcome == StepOutcome::kCollided) {
      rec.termination = "collision";
      RecordCounts(belief, &rec);
      break;
    }
    const bool bumped = outcome == StepOutcome::kBumped;
    state.last_step_bumped = bumped;
    if (observer) observer->OnSensorData(step, bumped ? nullptr : &u, z);
    const std::size_t alive_before = alive;
    monitor.BeforeStep(belief.hypotheses(), u, bumped, z);
    const Clock::time_point t_update = Clock::now();
    trace::Span update_span("belief.update");
    update_span.Arg("step", step).Arg("modes", static_cast<long long>(belief.size()));
    if (bumped) {
      // The bump is a measurement: only the hypotheses where u drives into an obstacle explain it.
      belief.Bump(u, bump, executor);
      monitor.AfterBump(belief.hypotheses());
    } else {
      belief.Move(u, executor);
    }
    belief.Observe(z, executor);
    monitor.AfterObserve(belief.hypotheses());
    if (!bumped && ep.remove_impossible_modes) {
      FreeSpaceEvidence free;
      if (ep.bump_sensing) {
        // No bump: the robot is not where its disk, shrunk by the bump tolerance, would touch.
        free = {FreeSpaceEvidence::Rule::kDisk, sc.robot_radius_m, ep.bump_tolerance_sigmas, ep.bump_tolerance_min_m};
      } else if (exploring) {
        free = {FreeSpaceEvidence::Rule::kDisk, sc.robot_radius_m + xp.clearance_m, 0.0, xp.constraint_margin_m};
      } else {
        free = {FreeSpaceEvidence::Rule::kConfigured, sc.robot_radius_m, 0.0, 0.0};
      }
      belief.ApplyFreeSpace(free);
    }
    rec.belief_update_s += Seconds(t_update, Clock::now());
    RecordCounts(belief, &rec);
    if (observer) observer->OnStep(robot->step, truth, belief.hypotheses());
    monitor.AfterStep(belief.hypotheses(), truth, step);

    // Algorithm 3, line 7.
    LoopStepState s;
    s.bumped = bumped;
    s.exploring = exploring;
    s.next_control = k;
    s.policy_steps = policy.controls.size();
    alive = count_alive();
    s.modes = belief.size();
    s.alive_before = alive_before;
    s.alive = alive;
    s.policy_modes = policy_modes;
    s.step = step;
    s.last_replan_step = last_replan_step;
    s.observation_changed = exploring && !bumped && k < policy.controls.size() && ObservedIds(z) != observed_ids;
    const ReplanTrigger trigger = NextReplan(s, ep, xp.max_planning_modes, [&] {
      return LookaheadCollision(belief.hypotheses(), policy.controls, k, ep.lookahead_steps, models,
                                ep.lookahead_skips_accepted_modes ? &accepted : nullptr);
    });
    if (trigger.mark_visited) mark_visited();
    if (trigger.replan) {
      have_policy = false;
      reason = trigger.reason;
    }
  }

  rec.steps = step;
  rec.planning_compute_s = planning_s;
  rec.localized = belief.Localized();
  rec.accepted_risk = 1.0 - survive;
  rec.true_mode_lost_step = monitor.lost_step();
  rec.true_mode_lost_cause = monitor.lost_cause();
  FinishVerdict(belief.hypotheses(), truth, ep, &rec);
  FinishOracle(&rec);
  rec.wall_s = Seconds(t_episode, Clock::now());
  if (shadow) {
    rec.shadow_enabled = true;
    rec.shadow_pf = shadow->Finish(robot->truth);
  }
  if (final_belief) *final_belief = belief.TakeHypotheses();
  return rec;
}

}  // namespace m3p
