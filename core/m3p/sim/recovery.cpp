#include "m3p/sim/recovery.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Cholesky>

#include <optional>
#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/planning/distinguishing_targets.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/sim/particle_recovery.hpp"
#include "m3p/sim/shadow_filter.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Does any mode (but those in `skip`, sorted labels), propagated noise-free along controls[k, k + horizon),
// collide?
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

}  // namespace

std::unique_ptr<MultiModalPlanner> MakeMultiModalPlanner(const PlannerConfig& config) {
  // The rollouts model the execution that follows them: one source for the look-ahead and the
  // impossible-mode rule (ExecutionParams), not two settings to keep equal.
  Nbm3pParams p = config.nbm3p;
  p.rollout.lookahead_steps = config.execution.lookahead_steps;
  p.rollout.unprotected_steps = config.execution.min_steps_between_lookahead_replans;
  p.rollout.remove_impossible_modes = config.execution.remove_impossible_modes;
  if (config.planner == "nbm3p") return std::make_unique<Nbm3pPlanner>(p);
  if (config.planner == "random") return std::make_unique<RandomPolicyPlanner>(p);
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

RecoveryStart StartRecovery(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                            const Executor& executor, const Pose& kidnap_pose) {
  RecoveryStart start;
  RecoveryRecord& rec = start.record;
  rec.scenario = world.scenario().name;
  rec.planner = config.planner;
  rec.seed = seed;
  rec.threads = executor.NumThreads();
  rec.uniqueness_nodes = static_cast<int>(world.graph().size());
  rec.uniqueness_edges = static_cast<int>(world.graph().num_edges());
  rec.kidnap_pose = kidnap_pose;
  start.planner = MakeMultiModalPlanner(config);
  start.post = MakePathPostProcessor(config.path_post_processor, world.map(), config.ceres);
  ResolveControlsKind(config.nbm3p.controls, start.post.get());  // throws InputError for an unknown name
  if (const std::string bad = config.nbm3p.tracking.Invalid(); !bad.empty())
    throw InputError("planner configuration", "tracking." + bad.substr(0, bad.find(':')),
                     bad.substr(bad.find(':') + 2));
  return start;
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
  if (choice.best >= 0) {
    r.chosen_source_label = candidates[choice.best].source_label;
    r.chosen_steps = static_cast<int>(candidates[choice.best].controls.size());
    r.best_score = choice.scores.empty() ? 0.0 : choice.scores[choice.best];
  }
}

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

// Is the true pose covered by some mode: within the correctness tolerances of its mean, or inside its
// chi-square(3) 0.999 ellipsoid? (Evaluation only.)
constexpr double kChi2Dof3Q999 = 16.27;
bool Covers(const Mode& m, const Pose& truth, const ExecutionParams& ep) {
  Pose d = truth - m.g.mean;
  d[2] = WrapAngle(d[2]);
  if (d.head<2>().norm() <= ep.correct_position_m && std::abs(d[2]) <= ep.correct_heading_rad) return true;
  return d.dot(m.g.cov.ldlt().solve(d)) <= kChi2Dof3Q999;
}
// Label of the covering mode closest to the truth in Mahalanobis distance, -1 if none.
int CoveringLabel(const GaussianMixture& belief, const Pose& truth, const ExecutionParams& ep) {
  int label = -1;
  double best = std::numeric_limits<double>::infinity();
  for (const Mode& m : belief.modes()) {
    if (!Covers(m, truth, ep)) continue;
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
bool HasLabel(const GaussianMixture& belief, int label) {
  for (const Mode& m : belief.modes())
    if (m.label == label) return true;
  return false;
}

// The observed IDs as a sorted list (an exploratory motion is re-decided when they change).
std::vector<int> ObservedIds(const std::vector<LandmarkObservation>& z) {
  std::vector<int> ids;
  for (const LandmarkObservation& o : z) ids.push_back(o.id);
  std::sort(ids.begin(), ids.end());
  return ids;
}

RecoveryRecord RecoverOnMixture(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                                const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                                GaussianMixture* final_belief, const GaussianMixture* start_belief);
}  // namespace

// The belief is the mixture (below) or the particle set (particle_recovery.cpp); the shadow particle
// filter, when enabled, sees every measurement update's data through the observer chain.
RecoveryRecord Recover(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                       const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                       GaussianMixture* final_belief, const GaussianMixture* start_belief) {
  if (config.belief != "gmm" && config.belief != "particles")
    throw InputError("planner configuration", "belief", "expected gmm or particles, got '" + config.belief + "'");
  if (start_belief && config.belief == "particles")
    throw InputError("planner configuration", "belief", "a given start belief needs belief = gmm");
  std::optional<ShadowParticleFilter> shadow;
  if (config.shadow_pf.enabled) {
    shadow.emplace(world, config, seed, executor, observer);
    observer = &*shadow;
  }
  RecoveryRecord rec =
      config.belief == "particles"
          ? RecoverOnParticles(world, config, seed, executor, observer, robot, max_steps, final_belief)
          : RecoverOnMixture(world, config, seed, executor, observer, robot, max_steps, final_belief, start_belief);
  if (shadow) {
    rec.shadow_enabled = true;
    rec.shadow_pf = shadow->Finish(robot->truth);
  }
  return rec;
}

namespace {

RecoveryRecord RecoverOnMixture(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                                const Executor& executor, EpisodeObserver* observer, RobotState* robot, int max_steps,
                                GaussianMixture* final_belief, const GaussianMixture* start_belief) {
  const Clock::time_point t_episode = Clock::now();
  const Scenario& sc = world.scenario();
  const Models models = world.models();
  const double dt = world.motion().params().dt_s;
  const ExecutionParams& ep = config.execution;
  ExplorationParams xp = config.exploration;
  xp.bump_sensing = config.execution.bump_sensing;
  const bool paper_selection = config.planner == "nbm3p" && config.nbm3p.selection == PolicySelection::kPaper;

  Pose& truth = robot->truth;
  RecoveryStart start = StartRecovery(world, config, seed, executor, truth);
  RecoveryRecord& rec = start.record;
  const std::unique_ptr<MultiModalPlanner> planner = std::move(start.planner);
  const std::unique_ptr<PathPostProcessor> post = std::move(start.post);

  // Algorithm 1, with the robot standing at the kidnap pose.
  const SenseFn sense = [&](int iteration, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing,
            {static_cast<std::uint64_t>(robot->step), static_cast<std::uint64_t>(iteration)});
    world.sensor().ObserveNoisy(truth, rng, z);
    if (observer) observer->OnSensorData(0, nullptr, *z);
  };
  Clock::time_point t0 = Clock::now();
  InitialBeliefResult initial;
  if (start_belief) {
    initial.belief = *start_belief;
  } else {
    initial = GenerateInitialBelief(world.map(), sc.robot_radius_m, world.sensor(), world.motion(), config.gmm,
                                    config.initial_belief, seed, sense, executor);
  }
  rec.belief_generation_s = Seconds(t0, Clock::now());
  rec.initial_samples = initial.samples;
  rec.initial_prefilter_survivors = initial.prefilter_survivors;
  rec.initial_iterations = initial.iterations;
  GaussianMixture belief = std::move(initial.belief);
  rec.initial_modes = static_cast<int>(belief.size());
  for (const Mode& m : belief.modes()) rec.initial_mode_means.push_back(m.g.mean);
  rec.mode_history.push_back(static_cast<int>(belief.size()));
  if (observer) observer->OnInitialBelief(belief, truth);
  int true_label = CoveringLabel(belief, truth, ep);
  if (true_label < 0) {
    rec.true_mode_lost_step = 0;
    rec.true_mode_lost_cause = "initial_belief";
  }

  PlanningContext ctx;
  ctx.models = models;
  ctx.graph = &world.graph();
  ctx.gmm = &config.gmm;
  ctx.post_processor = post.get();
  ctx.executor = &executor;
  ctx.seed = seed;
  std::vector<std::pair<int, int>> visited;  // (label, node): targets reached without progress
  ctx.visited_targets = &visited;

  // While the belief is too large to plan for, its updates are iterated EKF updates, as in
  // Algorithm 1: most of its modes are still lattice samples far outside the EKF's linear range.
  GmmParams large_gmm = config.gmm;
  large_gmm.measurement.iterations = std::max(1, config.initial_belief.iekf_iterations);

  std::vector<LandmarkObservation> z;
  CandidatePolicy policy;
  bool have_policy = false;
  bool exploring = false;         // the policy in hand is an exploratory motion
  std::vector<int> accepted;      // labels whose foreseen collision the policy accepted (sorted)
  std::vector<int> observed_ids;  // IDs seen when the exploratory motion was chosen
  int policy_modes = 0;           // modes when the policy was chosen
  std::size_t k = 0;
  std::string reason = "initial";
  int step = 0;
  int last_replan_step = 0;
  double planning_s = rec.belief_generation_s;
  double survive = 1.0;           // prod (1 - accepted risk)
  int uninformative_motions = 0;  // exploratory motions in a row expected to learn nothing
  bool last_step_bumped = false;  // the last step was a bump: in contact ahead

  // The policy's (mode, target) reached or bumped without progress: not chosen again for that mode.
  auto mark_visited = [&] {
    if (policy.source_label < 0 || policy.target_node < 0) return;
    const std::pair<int, int> key(policy.source_label, policy.target_node);
    const auto at = std::lower_bound(visited.begin(), visited.end(), key);
    if (at == visited.end() || *at != key) visited.insert(at, key);
  };
  auto end_unsolvable = [&](const char* why) {
    rec.termination = "unsolvable";
    rec.unsolvable_reason = why;
  };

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
      if ((ep.max_replans > 0 && static_cast<int>(rec.replans.size()) >= ep.max_replans) ||
          (ep.max_planning_s > 0.0 && planning_s >= ep.max_planning_s)) {
        rec.termination = "compute_budget";
        break;
      }
      ReplanRecord r;
      r.step = step;
      r.reason = reason;
      r.modes_before = static_cast<int>(belief.size());
      for (const Mode& m : belief.modes()) r.mode_labels.push_back(m.label);
      ctx.replan_index = static_cast<int>(rec.replans.size());
      t0 = Clock::now();
      std::vector<int> targets;
      std::vector<CandidatePolicy> candidates;
      PolicyChoice choice;
      bool explore = static_cast<int>(belief.size()) > xp.max_planning_modes;
      if (!explore) {
        ctx.targets_per_mode = 0;
        targets = planner->SelectTargets(belief, ctx);
        const Clock::time_point t1 = Clock::now();
        r.targets_s = Seconds(t0, t1);
        // Candidates and rollouts as one pipelined step (no barrier between them); the record keeps
        // each phase's work (summed over threads), the pipeline's wall time and its critical path.
        auto plan = [&] {
          const Clock::time_point p0 = Clock::now();
          PlanResult planned = planner->PlanAndChoose(belief, targets, ctx);
          r.pipeline_s += Seconds(p0, Clock::now());
          r.candidates_s += planned.candidates_work_s;
          r.rollouts_s += planned.rollouts_work_s;
          r.span_s += planned.span_s;
          candidates = std::move(planned.candidates);
          choice = std::move(planned.choice);
        };
        plan();
        r.targets_per_mode = std::max(1, config.nbm3p.targets_per_mode);
        // Nothing informative within the risk bound: the next-best targets, once.
        if (!choice.informative && !paper_selection && ep.fallback_targets_per_mode > r.targets_per_mode) {
          ctx.targets_per_mode = ep.fallback_targets_per_mode;
          plan();
          r.targets_per_mode = ep.fallback_targets_per_mode;
        }
        explore = !choice.informative && !paper_selection;
        // (With a bumper the walls may tell twins apart that no view does: exploration first, below.)
        if (explore && !ep.bump_sensing &&
            NoModeCanBeSingledOut(belief, world.graph(), models, config.nbm3p.distinguish)) {
          r.kind = "none";
          r.compute_s = Seconds(t0, Clock::now());
          planning_s += r.compute_s;
          rec.replans.push_back(r);
          end_unsolvable("indistinguishable");
          break;
        }
      }
      if (explore) {
        // Information first: an exploratory motion chosen on the belief itself.
        const Clock::time_point t1 = Clock::now();
        xp.blocked_ahead = last_step_bumped;
        const ExplorationChoice xc = ChooseExplorationMotion(belief, models, xp, config.gmm.measurement, executor);
        r.rollouts_s += Seconds(t1, Clock::now());
        r.kind = "exploration";
        candidates.clear();
        choice = PolicyChoice{};
        choice.modes = static_cast<int>(belief.size());
        rec.required_risk = xc.min_informative_risk;
        const bool within = xc.best >= 0 && rec.exploration_motions < xp.max_motions;
        const bool usable = within && xc.motions[xc.best].information > 0.0;
        // A large belief may also move without information (the next choice sees new places), a few
        // times in a row; a small one that NBM3P could not help has nothing left to try.
        // With a bumper any belief may: a drive that tells nothing about views may still bump somewhere.
        const bool large = static_cast<int>(belief.size()) > xp.max_planning_modes || ep.bump_sensing;
        if (usable || (large && within && uninformative_motions < xp.max_uninformative_motions)) {
          uninformative_motions = usable ? 0 : uninformative_motions + 1;
          const ExplorationMotion& mo = xc.motions[xc.best];
          CandidatePolicy c;
          c.source_mode = static_cast<int>(belief.MostLikely());
          c.source_label = -1;
          c.start = belief[c.source_mode].g.mean;
          c.controls = mo.controls;
          c.waypoints = NominalTrajectory(world.motion(), c.start, c.controls);
          c.target = c.waypoints.back();
          c.path_length_m = mo.drive_m;
          candidates.push_back(std::move(c));
          choice.best = 0;
          choice.scores = {mo.information};
          choice.information = {mo.information};
          choice.risk = {mo.risk};
          choice.informative = mo.information > 0.0;
        }
      }
      r.compute_s = Seconds(t0, Clock::now());
      planning_s += r.compute_s;
      r.targets = targets;
      RecordCandidates(candidates, choice, &r, &rec);
      r.risks = choice.risk;
      r.informative = choice.informative;
      if (choice.best >= 0) {
        r.chosen_risk = choice.risk.empty() ? 0.0 : choice.risk[choice.best];
        r.chosen_information = choice.information.empty() ? 0.0 : choice.information[choice.best];
      } else {
        r.kind = explore ? "none" : r.kind;
      }
      if (observer) observer->OnReplan(belief, targets, candidates, choice, r);
      rec.replans.push_back(r);
      if (choice.best < 0) {
        if (explore) {
          const bool twins = ep.bump_sensing && static_cast<int>(belief.size()) <= xp.max_planning_modes &&
                             NoModeCanBeSingledOut(belief, world.graph(), models, config.nbm3p.distinguish);
          end_unsolvable(twins ? "indistinguishable" : "no_admissible_motion");
        } else {
          rec.termination = "no_candidates";
        }
        break;
      }
      // The hypotheses whose collision this choice accepted (its risk): the look-ahead lets them be.
      accepted.clear();
      if (!explore && !choice.rollouts.empty()) {
        const std::size_t m = belief.size();
        for (std::size_t i = 0; i < m; ++i)
          if (choice.rollouts[choice.best * m + i].risk_collision) accepted.push_back(belief[i].label);
        std::sort(accepted.begin(), accepted.end());
      }
      survive *= 1.0 - r.chosen_risk;
      exploring = explore;
      if (exploring) {
        ++rec.exploration_motions;
        observed_ids = ObservedIds(z);
      }
      policy = std::move(candidates[choice.best]);
      have_policy = true;
      policy_modes = static_cast<int>(belief.size());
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
      rec.mode_history.push_back(static_cast<int>(belief.size()));
      break;
    }
    const bool bumped = outcome == StepOutcome::kBumped;
    last_step_bumped = bumped;
    if (observer) observer->OnSensorData(step, bumped ? nullptr : &u, z);
    const std::size_t before = belief.size();
    const bool large = static_cast<int>(belief.size()) > xp.max_planning_modes;
    // Evaluation only: the fit of the mode that covers the truth, before the update.
    MeasurementFit true_fit;
    if (true_label >= 0 && rec.true_mode_lost_step < 0) {
      for (const Mode& m : belief.modes()) {
        if (m.label != true_label) continue;
        Gaussian g = m.g;
        if (!bumped) EkfPredict(world.motion(), u, &g);
        true_fit = UpdateWithObservations(world.sensor(), z, config.gmm.measurement, &g, /*update_state=*/false);
      }
    }
    const Clock::time_point t_update = Clock::now();
    bool true_survived_bump = true;
    if (bumped) {
      // The bump is a measurement: only the modes where u drives into an obstacle explain it.
      belief.ApplyBump(world.map(), world.motion(), u, sc.robot_radius_m, ep.bump_tolerance_sigmas,
                       ep.bump_tolerance_min_m, 0.5, ep.bump_contact_update);
      true_survived_bump = true_label < 0 || HasLabel(belief, true_label);
    } else {
      belief.Predict(world.motion(), u, executor);
    }
    belief.Update(world.sensor(), z, large ? large_gmm : config.gmm, dt, executor);
    const bool true_survived_update = true_label < 0 || HasLabel(belief, true_label);
    if (!bumped && ep.remove_impossible_modes) {
      if (ep.bump_sensing) {
        // No bump: the robot is not where its disk, shrunk by the bump tolerance, would touch.
        belief.RemoveColliding(world.map(), sc.robot_radius_m, ep.bump_tolerance_sigmas, ep.bump_tolerance_min_m);
      } else if (exploring) {
        belief.RemoveColliding(world.map(), sc.robot_radius_m + xp.clearance_m, 0.0, xp.constraint_margin_m);
      } else {
        belief.RemoveImpossibleWith(world.map(), sc.robot_radius_m, config.gmm);
      }
    }
    rec.belief_update_s += Seconds(t_update, Clock::now());
    rec.mode_history.push_back(static_cast<int>(belief.size()));
    if (observer) observer->OnStep(robot->step, truth, belief);
    if (rec.true_mode_lost_step < 0) {
      const int now = CoveringLabel(belief, truth, ep);
      if (now < 0) {
        rec.true_mode_lost_step = step;
        if (!true_survived_bump) {
          rec.true_mode_lost_cause = "bump";
        } else if (!true_survived_update) {
          rec.true_mode_lost_cause = (true_fit.n_unexpected + true_fit.n_missed) > 0 ? "pruned_unexplained" : "pruned";
        } else if (!HasLabel(belief, true_label)) {
          rec.true_mode_lost_cause = "impossible";
        } else {
          rec.true_mode_lost_cause = "diverged";
        }
      }
      true_label = now;
    }

    // Algorithm 3, line 7: replan on a change in the number of modes or a foreseen violation. An
    // exploratory motion of a large belief goes on through mode changes (samples leave at almost every
    // step) and is chosen again when what the robot sees changes.
    if (bumped) {
      // The policy in hand drives on into the obstacle: choose again from the contact. A bump that
      // told no mode apart is progress for no mode: its target is not chosen again for its mode (as a
      // target reached without progress), or NBM3P would plan the same bump again.
      if (!exploring && belief.size() == before) mark_visited();
      have_policy = false;
      reason = "bump";
      continue;
    }
    if (exploring) {
      if (k >= policy.controls.size()) {
        have_policy = false;
        reason = "policy_done";
      } else if (ObservedIds(z) != observed_ids) {
        have_policy = false;
        reason = "observation_changed";
      } else if (static_cast<int>(belief.size()) <= xp.max_planning_modes && policy_modes > xp.max_planning_modes) {
        have_policy = false;
        reason = "modes_changed";
      } else if (policy_modes <= xp.max_planning_modes && belief.size() != before) {
        have_policy = false;
        reason = "modes_changed";
      }
      continue;
    }
    const bool few = static_cast<int>(belief.size()) <= ep.replan_every_change_up_to_modes;
    if (belief.size() != before &&
        (few || static_cast<double>(belief.size()) < ep.replan_drop_fraction * policy_modes)) {
      have_policy = false;
      reason = "modes_changed";
    } else if (k >= policy.controls.size()) {
      have_policy = false;
      reason = "policy_done";
      if (static_cast<int>(belief.size()) == policy_modes) mark_visited();
    } else if (step - last_replan_step >= ep.min_steps_between_lookahead_replans &&
               LookaheadCollision(belief, policy.controls, k, ep.lookahead_steps, models,
                                  ep.lookahead_skips_accepted_modes ? &accepted : nullptr)) {
      have_policy = false;
      reason = "lookahead_collision";
    }
  }

  rec.steps = step;
  rec.planning_compute_s = planning_s;
  rec.localized = belief.size() == 1;
  rec.final_true_pose = truth;
  rec.accepted_risk = 1.0 - survive;
  FinishVerdict(belief, truth, ep, &rec);
  rec.wall_s = Seconds(t_episode, Clock::now());
  if (final_belief) *final_belief = std::move(belief);
  return rec;
}

}  // namespace

}  // namespace m3p
