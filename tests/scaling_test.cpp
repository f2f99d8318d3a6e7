// The many-modes machinery: the fast rollout model agrees with the exact one on a corpus of beliefs,
// the pipelined replan gives the same candidates and choice as the two phases one after the other,
// results are bit-identical at any thread count with 64 modes, the pipeline runs every task once, and
// the native RRT* backend plans valid, deterministic paths.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

// Algorithm 1's belief at the scenario's kidnap pose, sensed as Recover senses it.
GaussianMixture KidnapBelief(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed) {
  const Scenario& sc = world.scenario();
  const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
    world.sensor().ObserveNoisy(*sc.kidnap, rng, z);
  };
  return GenerateInitialBelief(world.map(), sc.robot_radius_m, world.sensor(), world.motion(), config.gmm,
                               config.initial_belief, seed, sense)
      .belief;
}

PlanningContext Context(const RecoveryWorld& world, const PlannerConfig& config, const Executor& ex, std::uint64_t seed,
                        int replan) {
  PlanningContext ctx;
  ctx.models = world.models();
  ctx.graph = &world.graph();
  ctx.gmm = &config.gmm;
  ctx.executor = &ex;
  ctx.seed = seed;
  ctx.replan_index = replan;
  return ctx;
}

void ExpectSameRollouts(const std::vector<RolloutResult>& a, const std::vector<RolloutResult>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].gain, b[k].gain) << "pair " << k;
    EXPECT_EQ(a[k].modes_before, b[k].modes_before) << "pair " << k;
    EXPECT_EQ(a[k].modes_after, b[k].modes_after) << "pair " << k;
    EXPECT_EQ(a[k].steps, b[k].steps) << "pair " << k;
    EXPECT_EQ(a[k].collision_step, b[k].collision_step) << "pair " << k;
    EXPECT_EQ(a[k].entropy_before, b[k].entropy_before) << "pair " << k;
    EXPECT_EQ(a[k].entropy_after, b[k].entropy_after) << "pair " << k;
    EXPECT_EQ(a[k].robot_collided, b[k].robot_collided) << "pair " << k;
    EXPECT_EQ(a[k].risk_collision, b[k].risk_collision) << "pair " << k;
    EXPECT_EQ(a[k].first_change_step, b[k].first_change_step) << "pair " << k;
  }
}

// Fast against exact: every integer field the same, the entropies within `entropy_tol` nats (the fast
// model neglects the small innovations of agreeing observations). Returns the pairs that differ.
int CountDifferentRollouts(const std::vector<RolloutResult>& exact, const std::vector<RolloutResult>& fast,
                           double entropy_tol) {
  EXPECT_EQ(exact.size(), fast.size());
  int differ = 0;
  for (std::size_t k = 0; k < exact.size() && k < fast.size(); ++k) {
    const RolloutResult &e = exact[k], &f = fast[k];
    const bool same = e.gain == f.gain && e.modes_before == f.modes_before && e.modes_after == f.modes_after &&
                      e.steps == f.steps && e.collision_step == f.collision_step &&
                      e.robot_collided == f.robot_collided && e.risk_collision == f.risk_collision &&
                      e.first_change_step == f.first_change_step && e.entropy_before == f.entropy_before &&
                      std::abs(e.entropy_after - f.entropy_after) <= entropy_tol;
    if (!same) ++differ;
  }
  return differ;
}

// Records every replan's belief and candidates of a recovery, to build the corpus.
struct Corpus final : EpisodeObserver {
  std::vector<std::pair<GaussianMixture, std::vector<CandidatePolicy>>> replans;
  void OnReplan(const GaussianMixture& b, const std::vector<int>&, const std::vector<CandidatePolicy>& c,
                const PolicyChoice&, const ReplanRecord&) override {
    if (!c.empty()) replans.emplace_back(b, c);
  }
};

// The fast model against the exact one (RolloutPolicy, the reference) on every replan of real
// recoveries in look-alike worlds: the six corridors of the paper (seeds 1-2) and eight rooms, under
// the default rules (avoidable collisions, chance-constrained selection, modes then entropy). On these
// beliefs the fast model's rules hold (a mode that sees what the hypothesis sees keeps its weight, one
// that is charged an unexplained measurement drops below delta_w): every integer field of every
// (candidate, hypothesis) pair is the same, the entropies agree to kEntropyTol nats, and the choice is
// the same. profiles/ALGORITHMS.md gives the measured agreement.
TEST(FastRollout, AgreesWithExactOnLookAlikeCorpus) {
  constexpr double kEntropyTol = 1e-2;
  PlannerConfig config;
  config.nbm3p.rrt.backend = "native";
  struct Case {
    const char* scenario;
    std::uint64_t seed;
  };
  int replans = 0, pairs = 0, differ = 0, same_choice = 0;
  for (const Case& c : {Case{"six_corridor", 1}, Case{"six_corridor", 2}, Case{"rooms:8", 1}}) {
    SCOPED_TRACE(std::string(c.scenario) + " seed " + std::to_string(c.seed));
    const Scenario sc = LoadScenario(c.scenario);
    const RecoveryWorld world(sc, config, c.seed);
    Corpus corpus;
    const TbbExecutor ex(2);
    (void)RunRecovery(world, config, c.seed, ex, &corpus);
    ASSERT_FALSE(corpus.replans.empty());
    for (const auto& [belief, candidates] : corpus.replans) {
      const PlanningContext ctx = Context(world, config, ex, c.seed, 0);
      RolloutParams exact = config.nbm3p.rollout, fast = config.nbm3p.rollout;
      exact.model = "exact";
      fast.model = "fast";
      const std::vector<RolloutResult> e = RolloutMatrix(belief, candidates, ctx, exact);
      const std::vector<RolloutResult> f = RolloutMatrix(belief, candidates, ctx, fast);
      pairs += static_cast<int>(e.size());
      differ += CountDifferentRollouts(e, f, kEntropyTol);
      const PolicyChoice ce = ScorePolicies(belief, candidates, e, config.nbm3p);
      const PolicyChoice cf = ScorePolicies(belief, candidates, f, config.nbm3p);
      same_choice += ce.best == cf.best && ce.informative == cf.informative ? 1 : 0;
      ++replans;
    }
  }
  std::printf("fast vs exact: %d of %d pairs differ, the same choice in %d of %d replans\n", differ, pairs, same_choice,
              replans);
  EXPECT_GE(replans, 8);
  EXPECT_EQ(differ, 0);
  EXPECT_EQ(same_choice, replans);
}

// Known answers of the fast model on a hand-made belief, each also checked against the exact model.
// A 20 m x 4 m corridor with look-alike landmarks (ID 1) at x = 2 and x = 12 and a unique one (ID 2) at
// x = 16, all at y = 2.6; m0 at (2, 2) and m1 at (12, 2) see the same, m2 at (6.5, 1) sees nothing.
TEST(FastRollout, KnownAnswersMatchExact) {
  World world{Bounds{0, 20, 0, 4}, {}};
  const CollisionMap map(world);
  const UnicycleModel motion(UnicycleParams{});
  const LandmarkSensor sensor({{1, Vec2(2, 2.6)}, {1, Vec2(12, 2.6)}, {2, Vec2(16, 2.6)}}, test::SensorWithRange(2.0),
                              map);
  const Models models{&map, &motion, &sensor, 0.3};
  Mat3 cov = Mat3::Zero();
  cov.diagonal() << 1e-4, 1e-4, 1e-5;
  const GaussianMixture belief({Mode{{Pose(2, 2, 0), cov}, 0.4, 0, 0}, Mode{{Pose(12, 2, 0), cov}, 0.4, 0, 1},
                                Mode{{Pose(6.5, 1, 0), cov}, 0.2, 0, 2}});
  const GmmParams gmm;
  RolloutParams params;
  params.collision_model = CollisionModel::kPaper;
  auto check = [&](const std::vector<Control>& controls) {
    std::vector<RolloutResult> fast(3), exact(3);
    RolloutAllHypotheses(belief, controls, models, gmm, params, fast.data());
    for (std::size_t i = 0; i < 3; ++i) exact[i] = RolloutPolicy(belief, controls, i, models, gmm, params);
    EXPECT_EQ(CountDifferentRollouts(exact, fast, 1e-3), 0);
    return fast;
  };
  // 4 m along x. Under m0 or m1, m2 (which sees no landmark 1) goes at the first step; the twins then
  // part when m1 reaches landmark 2 (in range from x = 16 - sqrt(2^2 - 0.6^2) = 14.09, about 42 steps
  // on) and m0, 10 m behind, sees nothing. Under m2, m0 and m1 are certain to see landmark 1 and go at
  // once: one mode left after the first step.
  const std::vector<RolloutResult> along = check(std::vector<Control>(80, Control(0.5, 0.0)));
  for (int i : {0, 1}) {
    EXPECT_EQ(along[i].modes_after, 1);
    EXPECT_NEAR(along[i].steps, 42, 1);  // 42 or 43, as the rounding of 42 steps of 5 cm falls
    EXPECT_EQ(along[i].collision_step, -1);
    EXPECT_EQ(along[i].gain, 2.0);
  }
  EXPECT_EQ(along[2].steps, 1);
  EXPECT_EQ(along[2].modes_after, 1);
  // Turn left, then 2 m up: m0 and m1 stay look-alikes and reach the wall y = 4 together (the disk of
  // radius 0.3 leaves the bounds past y = 3.7); m2 went at the first step. Every hypothesis ends in
  // a collision at the same step with both twins alive: gain (3 - 2) - c_fail / k.
  std::vector<Control> up(26, Control(0.0, 0.6));  // 1.56 rad
  up.insert(up.end(), 40, Control(0.5, 0.0));
  const std::vector<RolloutResult> wall = check(up);
  EXPECT_GT(wall[0].collision_step, 26);
  EXPECT_EQ(wall[0].collision_step, wall[1].collision_step);
  EXPECT_EQ(wall[0].modes_after, 2);
  EXPECT_EQ(wall[0].gain, -params.c_fail / wall[0].collision_step + 1.0);
  EXPECT_TRUE(wall[0].robot_collided);
  EXPECT_TRUE(wall[0].risk_collision);
  EXPECT_EQ(wall[0].first_change_step, 1);
  EXPECT_NEAR(wall[0].entropy_after, std::log(2.0), 1e-3);  // the twins, equal weights
  // The default model (kAvoidable): the collision comes long after the unprotected steps, so it is
  // neither charged nor a risk, and the rollout reports the belief 10 steps before it (the twins).
  params.collision_model = CollisionModel::kAvoidable;
  const std::vector<RolloutResult> avoidable = check(up);
  EXPECT_EQ(avoidable[0].collision_step, wall[0].collision_step);
  EXPECT_TRUE(avoidable[0].robot_collided);
  EXPECT_FALSE(avoidable[0].risk_collision);
  EXPECT_EQ(avoidable[0].modes_after, 2);
  EXPECT_EQ(avoidable[0].gain, 1.0);
  // kHypothesis needs the exact model: the fast one refuses it, at configuration time too.
  params.collision_model = CollisionModel::kHypothesis;
  std::vector<RolloutResult> out(3);
  EXPECT_THROW(RolloutAllHypotheses(belief, up, models, gmm, params, out.data()), InputError);
  Nbm3pParams nbm3p;
  nbm3p.rollout = params;
  nbm3p.rollout.model = "fast";
  try {
    const Nbm3pPlanner planner(nbm3p);
    ADD_FAILURE() << "fast + hypothesis accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rollout.collision_model"), std::string::npos) << e.what();
  }
  nbm3p.rollout.model = "exact";
  EXPECT_NO_THROW(Nbm3pPlanner{nbm3p});
  // ... and a configuration that sets both is refused where the parameters are read (CLI, studies).
  try {
    (void)MakePlannerConfig("nbm3p", {{"rollout.model", "fast"}, {"rollout.collision_model", "hypothesis"}}, "--set",
                            "planner", "--set");
    ADD_FAILURE() << "fast + hypothesis accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rollout.collision_model"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW((void)MakePlannerConfig("nbm3p", {{"rollout.model", "fast"}}, "--set"));
}

// The pipelined replan (PlanAndChoose) is the same as the two phases one after the other (one
// scoring function, ScorePolicies), for both rollout models, several RRT* variants and several
// targets per mode, fewer candidate source modes than modes, and both selection rules, whatever the
// executor. Jobs are (source mode, target rank, variant): rank 0 variant 0 keeps the paper's stream,
// so its candidate is the one a single-candidate planner plans.
TEST(Pipeline, SameAsPhasesOneAfterTheOther) {
  struct Rules {
    const char* model;
    int targets_per_mode;
    int max_candidate_modes;
    PolicySelection selection;
  };
  for (const Rules& rules :
       {Rules{"exact", 1, 16, PolicySelection::kChanceConstrained},
        Rules{"fast", 2, 3, PolicySelection::kChanceConstrained}, Rules{"fast", 1, 0, PolicySelection::kPaper}}) {
    SCOPED_TRACE(std::string(rules.model) + " targets " + std::to_string(rules.targets_per_mode));
    PlannerConfig config;
    config.nbm3p.rrt.backend = "native";
    config.nbm3p.rollout.model = rules.model;
    config.nbm3p.candidates_per_mode = 2;
    config.nbm3p.max_candidate_modes = rules.max_candidate_modes;
    config.nbm3p.selection = rules.selection;
    const Scenario& sc = test::SixCorridor();
    const RecoveryWorld world(sc, config, 3);
    const GaussianMixture belief = KidnapBelief(world, config, 3);
    const Nbm3pPlanner planner(config.nbm3p);
    PlanningContext serial = Context(world, config, Serial(), 3, 0);
    serial.targets_per_mode = rules.targets_per_mode;
    const std::vector<int> targets = planner.SelectTargets(belief, serial);
    const std::vector<CandidatePolicy> candidates = planner.GenerateCandidates(belief, targets, serial);
    const PolicyChoice choice = planner.ChoosePolicy(belief, candidates, serial);
    const std::vector<CandidateJob> jobs = CandidateJobs(belief, targets, serial, config.nbm3p);
    const std::size_t sources = CandidateSourceModes(belief, config.nbm3p).size();
    ASSERT_GE(jobs.size(), 2 * sources);
    if (rules.targets_per_mode == 1) {
      ASSERT_EQ(jobs.size(), 2 * sources);
    }
    if (rules.max_candidate_modes > 0 && belief.size() > static_cast<std::size_t>(rules.max_candidate_modes)) {
      EXPECT_EQ(sources, static_cast<std::size_t>(rules.max_candidate_modes));
    }
    ASSERT_GE(candidates.size(), 2u);
    for (int threads : {1, 2, 8}) {
      SCOPED_TRACE(threads);
      const TbbExecutor ex(threads);
      PlanningContext ctx = Context(world, config, ex, 3, 0);
      ctx.targets_per_mode = rules.targets_per_mode;
      const PlanResult r = planner.PlanAndChoose(belief, targets, ctx);
      ASSERT_EQ(r.candidates.size(), candidates.size());
      for (std::size_t j = 0; j < candidates.size(); ++j) {
        EXPECT_EQ(r.candidates[j].source_label, candidates[j].source_label);
        EXPECT_EQ(r.candidates[j].target_node, candidates[j].target_node);
        EXPECT_EQ(r.candidates[j].controls, candidates[j].controls);
      }
      EXPECT_EQ(r.choice.best, choice.best);
      EXPECT_EQ(r.choice.informative, choice.informative);
      EXPECT_EQ(r.choice.scores, choice.scores);
      EXPECT_EQ(r.choice.information, choice.information);
      EXPECT_EQ(r.choice.risk, choice.risk);
      ExpectSameRollouts(r.choice.rollouts, choice.rollouts);
      EXPECT_GT(r.candidates_work_s, 0.0);
      EXPECT_GT(r.rollouts_work_s, 0.0);
      EXPECT_LE(r.span_s, r.candidates_work_s + r.rollouts_work_s + 1e-12);
    }
    // The two variants of a (mode, target) are different RRT* runs; variant 0 is the single planner's.
    EXPECT_EQ(jobs[0].variant, 0);
    EXPECT_EQ(jobs[1].variant, 1);
    CandidatePolicy v0, v1, single;
    ASSERT_TRUE(PlanCandidate(belief, jobs[0].mode, jobs[0].target_node, serial, config.nbm3p, &v0, 0, 0));
    ASSERT_TRUE(PlanCandidate(belief, jobs[0].mode, jobs[0].target_node, serial, config.nbm3p, &v1, 0, 1));
    EXPECT_NE(v0.controls, v1.controls);
    Nbm3pParams one = config.nbm3p;
    one.candidates_per_mode = 1;
    const std::vector<CandidatePolicy> paper = Nbm3pPlanner(one).GenerateCandidates(belief, targets, serial);
    ASSERT_FALSE(paper.empty());
    EXPECT_EQ(paper[0].controls, v0.controls);
  }
}

// 64 modes (rooms:64, the fast model, the native RRT*): the first replan is bit-identical with the
// serial executor and with 1, 2 and 8 TBB threads, and so is the start of a recovery (40 steps).
TEST(Pipeline, IdenticalAcrossThreadCountsAtSixtyFourModes) {
  PlannerConfig config;
  config.gmm.delta_w = 1e-4;  // 64 equal modes weigh 1/64 each
  config.nbm3p.rrt.backend = "native";
  config.nbm3p.rollout.model = "fast";
  config.execution.max_steps = 40;
  const Scenario sc = LoadScenario("rooms:64");
  const std::uint64_t seed = 2;
  const RecoveryWorld world(sc, config, seed);
  const GaussianMixture belief = KidnapBelief(world, config, seed);
  ASSERT_EQ(belief.size(), 64u);
  const Nbm3pPlanner planner(config.nbm3p);
  const std::vector<int> targets = planner.SelectTargets(belief, Context(world, config, Serial(), seed, 0));
  const PlanResult reference = planner.PlanAndChoose(belief, targets, Context(world, config, Serial(), seed, 0));
  const RecoveryRecord serial = RunRecovery(world, config, seed, Serial());
  ASSERT_GE(serial.replans.size(), 1u);
  EXPECT_EQ(serial.initial_modes, 64);
  for (int threads : {1, 2, 8}) {
    SCOPED_TRACE(threads);
    const TbbExecutor ex(threads);
    const PlanResult r = planner.PlanAndChoose(belief, targets, Context(world, config, ex, seed, 0));
    ASSERT_EQ(r.candidates.size(), reference.candidates.size());
    for (std::size_t j = 0; j < r.candidates.size(); ++j)
      EXPECT_EQ(r.candidates[j].controls, reference.candidates[j].controls);
    EXPECT_EQ(r.choice.scores, reference.choice.scores);
    EXPECT_EQ(r.choice.best, reference.choice.best);
    ExpectSameRollouts(r.choice.rollouts, reference.choice.rollouts);
    if (threads == 1) continue;  // the recovery: serial against 2 and 8 threads
    const RecoveryRecord rec = RunRecovery(world, config, seed, ex);
    EXPECT_EQ(rec.mode_history, serial.mode_history);
    EXPECT_EQ(rec.final_true_pose, serial.final_true_pose);
    ASSERT_EQ(rec.replans.size(), serial.replans.size());
    for (std::size_t i = 0; i < rec.replans.size(); ++i) {
      EXPECT_EQ(rec.replans[i].scores, serial.replans[i].scores);
      EXPECT_EQ(rec.replans[i].chosen, serial.replans[i].chosen);
      EXPECT_EQ(rec.replans[i].candidate_labels, serial.replans[i].candidate_labels);
    }
  }
}

// Executor::Pipeline runs each first stage once and each of its second-stage tasks once, after it,
// and reports a time for each (the serial reference and TBB alike).
TEST(Pipeline, RunsEveryTaskOnceAfterItsFirstStage) {
  const TbbExecutor two(2), eight(8);
  for (const Executor* ex : {static_cast<const Executor*>(&Serial()), static_cast<const Executor*>(&two),
                             static_cast<const Executor*>(&eight)}) {
    const std::size_t n = 40;
    std::vector<std::atomic<int>> first(n);
    std::vector<std::vector<int>> second(n);
    std::vector<char> done(n, 0);
    PipelineTimes times;
    ex->Pipeline(
        n,
        [&](std::size_t j) -> std::size_t {
          ++first[j];
          second[j].assign(j % 5, 0);
          done[j] = 1;
          return j % 5;
        },
        [&](std::size_t j, std::size_t t) {
          EXPECT_TRUE(done[j]);  // the item's first stage has returned
          ++second[j][t];
        },
        &times);
    ASSERT_EQ(times.first_s.size(), n);
    for (std::size_t j = 0; j < n; ++j) {
      EXPECT_EQ(first[j].load(), 1);
      for (int c : second[j]) EXPECT_EQ(c, 1);
      EXPECT_EQ(times.second_s[j].size(), j % 5);
      EXPECT_GE(times.first_s[j], 0.0);
    }
    EXPECT_LE(times.Span(), times.FirstWork() + times.SecondWork());
  }
}

// Algorithm 1's prefilter predicts a lattice cell's landmarks once per position and applies the field
// of view per heading (LandmarkSensor::PreparePosition / PredictVisibleAt): the same predictions as
// PredictVisible for every pose and margin, on real worlds, with the omnidirectional sensor and a
// limited field of view; and the lattice is the same at any thread count.
TEST(Algorithm1, TwoStagePredictionEqualsPredictVisible) {
  int compared = 0, maybes = 0, nonempty = 0;
  for (const char* name : {"six_corridor", "rooms:8", "office:10001"}) {
    const Scenario sc = LoadScenario(name);
    const PlannerConfig config;
    const RecoveryWorld world(sc, config, 1);
    const LandmarkSensor& omni = *world.models().sensor;
    SensorParams limited_params = omni.params();
    limited_params.half_fov_rad = DegToRad(60);
    const LandmarkSensor limited(omni.landmarks(), limited_params, omni.map());
    const Bounds& b = omni.map().bounds();
    Rng rng(StreamKey(18, StreamPurpose::kMonteCarlo));
    LandmarkSensor::PositionView view;
    std::vector<PredictedLandmark> one, two;
    for (const LandmarkSensor* sensor : {&omni, &limited}) {
      for (int k = 0; k < 400; ++k) {
        const Vec2 p(rng.Uniform(b.x_min, b.x_max), rng.Uniform(b.y_min, b.y_max));
        for (double margin_m : {0.0, 0.02, 0.1, 0.4, 5.0}) {
          sensor->PreparePosition(p, margin_m, &view);
          for (double margin_rad : {0.0, 0.05, 0.3}) {
            for (int h = 0; h < 4; ++h) {
              const double heading = rng.Uniform(-kPi, kPi);
              sensor->PredictVisible(Pose(p.x(), p.y(), heading), margin_m, margin_rad, &one);
              sensor->PredictVisibleAt(view, heading, margin_rad, &two);
              ASSERT_EQ(one.size(), two.size()) << name << " at " << p.transpose() << " margin " << margin_m;
              for (std::size_t i = 0; i < one.size(); ++i) {
                EXPECT_EQ(one[i].landmark, two[i].landmark);
                EXPECT_EQ(one[i].id, two[i].id);
                EXPECT_EQ(one[i].visibility, two[i].visibility);
                maybes += one[i].visibility == Visibility::kMaybe;
              }
              nonempty += !one.empty();
              ++compared;
            }
          }
        }
      }
    }
    const InitialBeliefParams params;
    const TbbExecutor two_threads(2);
    EXPECT_EQ(SampleLatticePoses(omni.map(), sc.robot_radius_m, params, 5, nullptr),
              SampleLatticePoses(omni.map(), sc.robot_radius_m, params, 5, nullptr, two_threads))
        << name;
  }
  std::printf("compared %d, non-empty %d, maybe entries %d\n", compared, nonempty, maybes);
  // The corpus exercises both answers (not only empty predictions).
  EXPECT_GT(nonempty, compared / 4);
  EXPECT_GT(maybes, 100);
}

// The native RRT* backend: solves the rooms world's kidnap-to-target problems, every motion of the
// path valid for the planning radius (or the bare radius near the start), the path starts at the
// start and ends within the goal tolerance, and the same key gives the same path.
TEST(NativeRrtStar, ValidDeterministicPaths) {
  PlannerConfig config;
  const Scenario sc = LoadScenario("rooms:8");
  const RecoveryWorld world(sc, config, 1);
  RrtStarParams params = config.nbm3p.rrt;
  params.backend = "native";
  int solved = 0;
  for (int node = 0; node < 40; node += 4) {
    const Pose start = *sc.kidnap;
    const Pose goal = world.graph().node(node);
    const PlannedPath a = PlanRrtStar(world.map(), sc.robot_radius_m, start, goal, params, 17 + node);
    const PlannedPath b = PlanRrtStar(world.map(), sc.robot_radius_m, start, goal, params, 17 + node);
    EXPECT_EQ(a.waypoints, b.waypoints);
    if (!a.solved) continue;
    ++solved;
    const PlanValidity v = MakePlanValidity(world.map(), sc.robot_radius_m, start, params);
    ASSERT_GE(a.waypoints.size(), 2u);
    EXPECT_EQ(a.waypoints.front(), start);
    const Pose& end = a.waypoints.back();
    EXPECT_LE((Position(end) - Position(goal)).norm() + params.heading_weight * std::abs(WrapAngle(end[2] - goal[2])),
              params.goal_tolerance + 1e-9);
    double length = 0.0;
    for (std::size_t i = 1; i < a.waypoints.size(); ++i) {
      EXPECT_TRUE(v.MotionValid(Position(a.waypoints[i - 1]), Position(a.waypoints[i]))) << "node " << node;
      EXPECT_LE((Position(a.waypoints[i]) - Position(a.waypoints[i - 1])).norm(), params.range_m + 1e-9);
      length += (Position(a.waypoints[i]) - Position(a.waypoints[i - 1])).norm();
    }
    EXPECT_LE(length, a.cost + 1e-9);  // the cost adds the heading term
  }
  EXPECT_GE(solved, 7);
  // Another stream, another tree.
  const PlannedPath c = PlanRrtStar(world.map(), sc.robot_radius_m, *sc.kidnap, world.graph().node(8), params, 1);
  const PlannedPath d = PlanRrtStar(world.map(), sc.robot_radius_m, *sc.kidnap, world.graph().node(8), params, 2);
  if (c.solved && d.solved) {
    EXPECT_NE(c.waypoints, d.waypoints);
  }
}

}  // namespace
}  // namespace m3p
