// Recovering from a kidnapping anywhere (profiles/ALGORITHMS.md, "Recovering from a kidnapping
// anywhere"): the belief rules never leave a confident wrong mode, a blind kidnap explores or ends
// honestly, a two-mode belief on which every candidate of the paper's rules scores 0 still localizes,
// and recoveries from random kidnap poses end either correct or honestly unsolvable, never wrong.

#include <gtest/gtest.h>

#include "sanitized.hpp"

#include <cstdio>
#include <functional>
#include <cstdlib>
#include <iostream>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/distinguishing_targets.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/mission.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/belief/particle_belief.hpp"
#include "m3p/sim/recovery.hpp"
#include "m3p/sim/registry.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::SensorWithRange;
using test::SixCorridor;

Polygon Rect(double x0, double y0, double x1, double y1) {
  return Polygon{"rect", {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)}};
}

// six_corridor with the random kidnap pose a study draws for `seed`.
Scenario RandomlyKidnapped(std::uint64_t seed) {
  return WithKidnap(SixCorridor(), KidnapSpec::Parse("random", "test", "kidnap"), seed);
}

Scenario KidnappedAt(const Pose& pose) {
  Scenario s = SixCorridor();
  s.kidnap = pose;
  return s;
}

// six_corridor's robot has a bumper (the authors' iRobot Create); the honesty rules of a robot without
// one (a collision ends the recovery: the paper's reading) are tested with it ignored.
PlannerConfig Preset(const std::string& name, std::vector<std::pair<std::string, std::string>> set = {},
                     bool bumper = false) {
  if (!bumper) set.insert(set.begin(), {"execution.bumper", "false"});
  return MakePlannerConfig(name, set, "robust_recovery_test");
}

InitialBeliefResult AlgorithmOne(const RecoveryWorld& world, const PlannerConfig& config, const Pose& truth,
                                 std::uint64_t seed) {
  const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
    world.sensor().ObserveNoisy(truth, rng, z);
  };
  return GenerateInitialBelief(world.map(), world.scenario().robot_radius_m, world.sensor(), world.motion(), config.gmm,
                               config.initial_belief, seed, sense);
}

// The sanitizer build (M3P_SANITIZED=1 from tests/CMakeLists.txt) runs the long end-to-end loops on a
// few seeds: it checks memory and undefined behaviour, the release suite checks the rates.
int Seeds(int full, int sanitized) { return SanitizedBuild() ? sanitized : full; }

void Print(const std::string& what, const RecoveryRecord& r) {
  std::cout << what << " seed " << r.seed << ": " << r.termination
            << (r.unsolvable_reason.empty() ? "" : ":" + r.unsolvable_reason) << (r.correct ? " correct" : "")
            << (r.wrong_localization ? " WRONG" : "") << ", " << r.initial_modes << " initial modes, " << r.steps
            << " steps, " << r.replans.size() << " decisions, " << r.bumps << " bumps, required risk " << r.required_risk
            << ", planning "
            << r.planning_compute_s << " s\n";
}

// The east end of the top hall sees no landmark. The paper's prune leaves one of thousands of equally
// likely blind samples, 30 m from the truth: a confident wrong localization. The negligible-mass rule
// keeps them all, and the recovery then either explores or says that it cannot learn anything within
// its collision-risk bound; it never reports a wrong pose as localized.
TEST(RobustRecovery, BlindKidnapIsNeverConfidentlyWrong) {
  const Pose east(25.0, 28.5, 3.14);
  const Scenario scenario = KidnappedAt(east);
  std::vector<int> vis;
  {
    const PlannerConfig config;
    const RecoveryWorld world(scenario, config, 1);
    world.sensor().VisibleLandmarks(east, &vis);
    ASSERT_TRUE(vis.empty()) << "the pose must see no landmark";
    const InitialBeliefResult honest = AlgorithmOne(world, config, east, 1);
    EXPECT_GT(honest.belief.size(), 1000u);  // the data single nothing out
    double wmax = 0.0;
    for (const Mode& m : honest.belief.modes()) wmax = std::max(wmax, m.weight);
    EXPECT_LT(wmax, 0.01);
  }
  {
    const PlannerConfig paper = Preset("nbm3p_paper");
    const RecoveryWorld world(scenario, paper, 1);
    const InitialBeliefResult wrong = AlgorithmOne(world, paper, east, 1);
    ASSERT_EQ(wrong.belief.size(), 1u);
    EXPECT_GT((Position(wrong.belief[0].g.mean) - Position(east)).norm(), 5.0);
    const RecoveryRecord r = RunRecovery(scenario, paper, 1, Serial());
    EXPECT_TRUE(r.localized);
    EXPECT_TRUE(r.wrong_localization);  // the record calls it what it is
    EXPECT_FALSE(r.correct);
  }
  // Without a bumper (the paper's reading; with six_corridor's bumper the same kidnap localizes:
  // BumpSensing.EastHallBlindKidnapLocalizes).
  const RecoveryRecord r = RunRecovery(scenario, Preset("nbm3p"), 1, Serial());
  Print("blind (no bumper)", r);
  EXPECT_FALSE(r.wrong_localization);
  EXPECT_FALSE(r.collided);
  EXPECT_EQ(r.termination, "unsolvable");
  EXPECT_EQ(r.unsolvable_reason, "no_admissible_motion");
  EXPECT_GT(r.required_risk, PlannerConfig{}.exploration.max_collision_risk);  // it says what it would take
  EXPECT_GT(r.initial_modes, 1000);
}

// Issue 12's "episodes that cannot end well": the full mission kidnapped to the blind pose used to run
// 19,647 steps, end "lost_again" and print a rejoined policy of 0 nodes. Now the recovery ends at once
// ("unsolvable"), and the mission says that it ended there, not localized, without a second FIRM leg.
TEST(RobustRecovery, MissionWithABlindKidnapEndsHonestly) {
  const Scenario scenario = KidnappedAt(Pose(25.0, 28.5, 3.14));
  const PlannerConfig config = Preset("nbm3p");  // a robot without a bumper
  const RecoveryWorld world(scenario, config, 1);
  const TbbExecutor ex(2);
  const MissionRecord m = RunMission(world, config, config.firm, config.mission, 1, ex);
  std::cout << "blind mission: " << m.termination << ", recovery " << m.recovery.termination << ", " << m.steps
            << " steps\n";
  ASSERT_GE(m.kidnapped_at_step, 0);
  ASSERT_GE(m.lost_detected_at_step, 0);
  EXPECT_EQ(m.termination, "not_localized");
  EXPECT_EQ(m.recovery.termination, "unsolvable");
  EXPECT_FALSE(m.recovered);
  EXPECT_FALSE(m.reached_goal);
  EXPECT_TRUE(m.final_policy_nodes.empty());
  EXPECT_LT(m.steps, m.lost_detected_at_step + 100);

  // six_corridor's robot as it is, with its bumper: the bumps tell the blind hypotheses apart, the
  // recovery localizes and FIRM takes the robot to the goal.
  const PlannerConfig bumper;
  const RecoveryWorld bumper_world(scenario, bumper, 1);
  const MissionRecord b = RunMission(bumper_world, bumper, bumper.firm, bumper.mission, 1, ex);
  std::cout << "blind mission (bumper): " << b.termination << ", recovery " << b.recovery.termination << ", "
            << b.steps << " steps\n";
  EXPECT_TRUE(b.recovered);
  EXPECT_TRUE(b.recovery.correct);
  EXPECT_TRUE(b.reached_goal);
}

// With a collision-risk bound that admits exploration (30%), the east-hall kidnap explores first and
// localizes to the truth, or collides (the risk it was allowed to take: no bumper here); whatever
// happens, never to a wrong pose. Seeds 1-8: 4 correct and 4 collisions at main's Algorithm 1 (3
// collisions before its near-wall samples, issue 23); a collision-free run on every seed would need a
// bound the blind hall does not admit.
TEST(RobustRecovery, EastHallLocalizesByExploringFirst) {
  const Scenario scenario = KidnappedAt(Pose(25.0, 28.5, 3.14));
  const PlannerConfig config =
      Preset("nbm3p", {{"exploration.max_collision_risk", "0.3"}, {"nbm3p.max_collision_risk", "0.3"}});
  int correct = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const RecoveryRecord r = RunRecovery(scenario, config, seed, Serial());
    Print("east hall (risk 0.3) seed " + std::to_string(seed), r);
    EXPECT_FALSE(r.wrong_localization) << seed;
    EXPECT_GT(r.exploration_motions, 0) << seed;
    EXPECT_TRUE(r.correct || r.collided) << seed << ": " << r.termination;
    correct += r.correct ? 1 : 0;
  }
  EXPECT_GE(correct, 3);
}

// The paper's pose, seed 22, as issue 8 found it: two twin modes (the true corridor and its image under
// the world's half turn) on which every candidate of the paper's rules scores 0, so Algorithm 5 takes
// the lowest index every time and the robot shuttles. The same belief under m3p's rules localizes.
TEST(RobustRecovery, TwinModesWithZeroScoresMakeProgress) {
  const Pose truth(14.5, 37.0, 1.5708);
  const Pose twin(15.5, 1.0, 1.5708 - kPi);
  Mat3 cov = Mat3::Zero();
  cov.diagonal() << 0.02 * 0.02, 0.02 * 0.02, 0.005 * 0.005;  // as after localizing in a corridor
  std::vector<Mode> modes(2);
  modes[0].g = Gaussian{truth, cov};
  modes[1].g = Gaussian{twin, cov};
  modes[0].weight = modes[1].weight = 0.5;
  modes[0].label = 0;
  modes[1].label = 1;
  const GaussianMixture belief(modes);
  const std::uint64_t seed = 22;
  const Scenario scenario = KidnappedAt(truth);

  // The paper's rules: every candidate scores 0 (the livelock's precondition).
  const PlannerConfig paper = Preset("nbm3p_paper");
  const RecoveryWorld paper_world(scenario, paper, seed);
  {
    const std::unique_ptr<MultiModalPlanner> planner = std::make_unique<Nbm3pPlanner>(Nbm3pParamsOf(paper));
    const std::unique_ptr<PathPostProcessor> post =
        MakePathPostProcessor(paper.path_post_processor, paper_world.map(), paper.ceres);
    PlanningContext ctx;
    ctx.models = paper_world.models();
    ctx.graph = &paper_world.graph();
    ctx.gmm = &paper.gmm;
    ctx.post_processor = post.get();
    ctx.executor = &Serial();
    ctx.seed = seed;
    const std::vector<int> targets = planner->SelectTargets(belief, ctx);
    const std::vector<CandidatePolicy> candidates = planner->GenerateCandidates(belief, targets, ctx);
    const PolicyChoice choice = planner->ChoosePolicy(belief, candidates, ctx);
    ASSERT_FALSE(candidates.empty());
    for (double s : choice.scores) ASSERT_EQ(s, 0.0) << "a candidate of the paper's rules is informative here";
    EXPECT_FALSE(choice.informative);
  }
  // m3p's rules: the twins are told apart (the unique landmarks L1 at the centre), and the robot gets there.
  const PlannerConfig config;
  const RecoveryWorld world(scenario, config, seed);
  EXPECT_FALSE(Indistinguishable(belief[0].g, belief[1].g, world.graph(), world.models(), config.nbm3p.distinguish));
  RobotState robot{truth, 0};
  const RecoveryRecord r = Recover(world, config, seed, Serial(), nullptr, &robot, 3000, nullptr, &belief);
  Print("twins (default)", r);
  EXPECT_TRUE(r.correct);
  EXPECT_FALSE(r.collided);
  ASSERT_FALSE(r.replans.empty());
  EXPECT_TRUE(r.replans[0].informative);
}

// Twins that no place tells apart: the recovery ends at once with "unsolvable" (indistinguishable)
// instead of running to its step limit. Two identical rooms side by side, each with the same landmarks.
TEST(RobustRecovery, IndistinguishableTwinsEndUnsolvable) {
  Scenario s;
  s.name = "twin_rooms";
  s.source = "robust_recovery_test";
  s.world.bounds = Bounds{0, 20.2, 0, 8};
  s.world.obstacles.push_back(Rect(9.9, 0, 10.3, 8));
  s.robot_radius_m = 0.3;
  for (double x0 : {0.0, 10.3}) {  // the robot at (3, 3) sees three of them: one hypothesis per room
    s.landmarks.push_back({1, Vec2(x0 + 2.5, 2.0)});
    s.landmarks.push_back({2, Vec2(x0 + 4.0, 3.5)});
    s.landmarks.push_back({3, Vec2(x0 + 2.5, 4.5)});
    s.landmarks.push_back({4, Vec2(x0 + 7.0, 6.0)});
  }
  const Pose truth(3, 3, 0.3);
  s.kidnap = truth;
  PlannerConfig config;
  config.roadmap.count = 120;
  const RecoveryWorld world(s, config, 3);
  const RecoveryRecord r = RunRecovery(world, config, 3, Serial());
  Print("identical rooms", r);
  EXPECT_FALSE(r.wrong_localization);
  EXPECT_EQ(r.termination, "unsolvable");
  EXPECT_EQ(r.unsolvable_reason, "indistinguishable");
  EXPECT_EQ(r.initial_modes, 2);
  // It gives up after a look around, not after wandering (123 steps since the batch refit became
  // the default: its modes' consistent covariances let it try one more motion).
  EXPECT_LT(r.steps, 200);
}

// The top hall at (10, 29, 0) sees one landmark: every pose on a circle around each of its look-alikes
// explains it (152-206 modes at seeds 1-3), and every motion that could show a second landmark drives
// more of those hypotheses into a wall than the risk bound allows (required risk 0.087-0.13 with the
// sensor's near limit and Algorithm 1's rules of issue 23, which keep more of the circle's modes; above
// 0.5 without the limit: it leaves out the landmark's nearest circle of look-alike poses). The recovery says so at once (and what risk it would take) instead of spending
// minutes of planning; it never localizes wrongly. This is a robot without a bumper; with one, the bumps
// are evidence and the same kidnap localizes (BumpSensing.TopHallKidnapLocalizes).
TEST(RobustRecovery, TopHallSingleLandmarkEndsHonestlyAndFast) {
  const Scenario scenario = KidnappedAt(Pose(10.0, 29.0, 0.0));
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RecoveryRecord r = RunRecovery(scenario, Preset("nbm3p"), seed, Serial());  // no bumper
    Print("top hall (no bumper)", r);
    EXPECT_FALSE(r.wrong_localization);
    EXPECT_FALSE(r.collided);
    EXPECT_TRUE(r.correct || r.termination == "unsolvable") << r.termination;
    if (r.termination == "unsolvable") {
      // What it would take is more than the risk bound allows.
      EXPECT_GT(r.required_risk, ExplorationParams{}.max_collision_risk);
    }
    EXPECT_LT(r.replans.size(), 20u);
  }
}

// Recoveries from 20 random kidnap poses (collision free, uniform heading, from the seeds' kidnap
// streams; blind poses included): every one ends correct or honestly without a claim (unsolvable, or
// the compute budget spent); none is wrong, none collides. The budget ending is seen in the sanitizer
// build only: clang's floating point gives seed 2 other initial modes (195, not 184) and a recovery
// that bumps at nearly every decision until execution.max_replans (issue 23's follow-up).
TEST(RobustRecovery, RandomKidnapPosesAreCorrectOrHonest) {
  const TbbExecutor ex(2);
  const PlannerConfig config;
  int correct = 0, unsolvable = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Scenario scenario = RandomlyKidnapped(seed);
    const RecoveryRecord r = RunRecovery(scenario, config, seed, ex);
    Print("random kidnap", r);
    EXPECT_FALSE(r.wrong_localization) << seed;
    EXPECT_FALSE(r.collided) << seed;
    EXPECT_TRUE(r.correct || r.termination == "unsolvable" || r.termination == "compute_budget")
        << seed << ": " << r.termination;
    correct += r.correct;
    unsolvable += r.termination == "unsolvable";
  }
  std::cout << "random kidnap poses: " << correct << " correct, " << unsolvable << " unsolvable of 20\n";
  EXPECT_GE(correct, 14);
}

// Issue 23's step-0 wrong localizations (held-out seeds): the truth hard by a wall, 0.08 m from the
// east wall at seed 535. Algorithm 1's lattice kept only colliding points' neighbours inward, too far
// from the truth for its sample to survive the prefilter, while the truth's half-turn image had a close
// sample: one mode, 35 m away, "localized" without a step. With a sample in every free cell near walls
// (initial_belief.wall_subcells, the default 4) both seeds keep the truth's mode and localize correctly;
// with the old rule (0) and no near limit of the sensor (sensor.min_range_m = 0, the sensor of that
// session) seed 535 is wrong again, which is what this test guards against. (The near limit alone also
// keeps 2 modes there: the old rule with it localizes correctly.)
TEST(RobustRecovery, AlgorithmOneKeepsTheTruthHardByAWall) {
  const TbbExecutor ex(2);
  for (std::uint64_t seed : {535u, 2043u}) {
    const Scenario scenario = RandomlyKidnapped(seed);
    const RecoveryRecord r = RunRecovery(scenario, PlannerConfig{}, seed, ex);
    Print("near a wall", r);
    EXPECT_GE(r.initial_modes, 2) << seed;
    EXPECT_TRUE(r.correct) << seed << ": " << r.termination;
    EXPECT_FALSE(r.wrong_localization) << seed;
  }
  // The negative control is the release build's: under the sanitizers clang's floating point gives the
  // old lattice's samples other likelihoods (seed 535 keeps 2 modes there, and seed 2043 starts from
  // 3780), so the old rule's failure is a fact of gcc's arithmetic, not of the rule alone.
  if (SanitizedBuild()) return;
  Scenario scenario = RandomlyKidnapped(535);
  scenario.sensor.min_range_m = 0.0;
  // (Algorithm 1's later rules, the iterated prefilter and the explained modes' prune, keep the truth
  // there too: 2 modes, correct; the control takes them back as well.)
  const PlannerConfig old = MakePlannerConfig("nbm3p",
                                              {{"initial_belief.wall_subcells", "0"},
                                               {"initial_belief.prefilter_iterations", "1"},
                                               {"initial_belief.explained_relative_delta_w", "0.01"}},
                                              "test");
  const RecoveryRecord r = RunRecovery(scenario, old, 535, ex);
  EXPECT_EQ(r.initial_modes, 1);
  EXPECT_TRUE(r.wrong_localization);
}

// Issue 23's step-0 wrong localizations on generated offices, each on the truth's look-alike image
// after Algorithm 1 alone. Two rules of Algorithm 1 lost the truth's mode:
//  - office:10009 random 9013 (an unseen-study trial): the prefilter scored every sample by the plain
//    EKF's linearised fit at N(sample, Sigma_0); with landmarks 1-2 m away that fit of samples a
//    quarter cell and 15 degrees off the truth was far worse than the exact one, while the image had a
//    sample nearer its pose: no sample of the truth survived (3912 of 15348 did). The prefilter now
//    iterates the fit as Algorithm 1's updates do (initial_belief.prefilter_iterations, 5).
//  - office:13 random 5 and office:16 paper 5 (development worlds): the first observation was an
//    unlucky one for the truth (D^2 21.8 at the true pose over 3 landmarks, a 0.1% draw) and a lucky
//    one for the image (2.6), so the relative prune removed every mode of the truth although each had
//    explained every landmark; the image failed to explain the next observation (a certain landmark
//    missed) with nothing left to replace it. The relative prune now follows gmm.prune_rule
//    unexplained: a mode that has explained everything is kept unless it is below
//    initial_belief.explained_relative_delta_w (1e-6, the prefilter's ratio) x the heaviest.
// With both old rules each case is wrong again (the release build's negative control, as above).
TEST(RobustRecovery, AlgorithmOneKeepsATruthThatExplainsEverything) {
  const TbbExecutor ex(2);
  struct Case {
    const char* scenario;
    const char* kidnap;
    std::uint64_t seed;
  };
  const std::vector<Case> cases = {{"office:10009", "random", 9013}, {"office:13", "random", 5}, {"office:16", "paper", 5}};
  for (const Case& c : cases) {
    const Scenario scenario = WithKidnap(LoadScenario(c.scenario), KidnapSpec::Parse(c.kidnap, "test", "kidnap"), c.seed);
    for (bool old_rules : {false, true}) {
      if (old_rules && SanitizedBuild()) continue;
      std::vector<std::pair<std::string, std::string>> set = {{"execution.max_steps", "1"}};
      if (old_rules) {
        set.push_back({"initial_belief.prefilter_iterations", "1"});
        set.push_back({"initial_belief.explained_relative_delta_w", "0.01"});
      }
      const PlannerConfig config = MakePlannerConfig("nbm3p", set, "robust_recovery_test");
      const RecoveryRecord r = RunRecovery(scenario, config, c.seed, ex);
      Print(std::string(c.scenario) + (old_rules ? " old rules" : ""), r);
      if (old_rules) {
        EXPECT_TRUE(r.wrong_localization) << c.scenario << " " << c.seed;
        EXPECT_EQ(r.true_mode_lost_cause, "initial_belief") << c.scenario << " " << c.seed;
      } else {
        EXPECT_FALSE(r.wrong_localization) << c.scenario << " " << c.seed;
        EXPECT_NE(r.true_mode_lost_cause, "initial_belief") << c.scenario << " " << c.seed;
      }
    }
  }
}

// Issue 23's wrong localization at seed 1017 of the paper study (evaluation seeds): the random kidnap
// put the robot 0.03 m from landmark 92, turning in place on it. A bearing measured to 1 degree at a few
// centimetres pins the position to a millimetre through a linearisation that is wrong over the mode's
// spread, so the EKF modes there collapsed to sd 1 mm and 0.02 rad while 0.18 rad off the truth, and at
// step 52 the truth's mode could not explain the landmark (pruned_unexplained): localized 20 m away on
// the half-turn image. The sensor's near limit (sensor.min_range_m, 0.3 m) senses no landmark that close;
// the same seed then localizes correctly, and so does seed 1036 (whose truth Algorithm 1 lost the same
// way). Without the limit and without Algorithm 1's batch refit (the default since the eighth
// session) seed 1017 is wrong again (the release build's negative control, as above); the refit alone,
// without the limit, localizes it correctly too.
TEST(RobustRecovery, ALandmarkUnderTheRobotDoesNotCollapseTheTruthsMode) {
  const TbbExecutor ex(2);
  for (std::uint64_t seed : {1017u, 1036u}) {
    const Scenario scenario = RandomlyKidnapped(seed);
    const RecoveryRecord r = RunRecovery(scenario, PlannerConfig{}, seed, ex);
    Print("landmark under the robot", r);
    EXPECT_TRUE(r.correct) << seed << ": " << r.termination;
    EXPECT_FALSE(r.wrong_localization) << seed;
  }
  if (SanitizedBuild()) return;
  Scenario scenario = RandomlyKidnapped(1017);
  scenario.sensor.min_range_m = 0.0;
  const RecoveryRecord refit = RunRecovery(scenario, PlannerConfig{}, 1017, ex);
  Print("no near limit", refit);
  EXPECT_TRUE(refit.correct) << refit.termination;
  PlannerConfig no_refit;
  no_refit.initial_belief.batch_refit_iterations = 0;
  const RecoveryRecord r = RunRecovery(scenario, no_refit, 1017, ex);
  Print("no near limit, no refit", r);
  EXPECT_TRUE(r.wrong_localization);
  EXPECT_EQ(r.true_mode_lost_cause, "pruned_unexplained");
}

}  // namespace

namespace {

// --- A robot with a bumper (six_corridor's robot.bumper, used unless execution.bumper = false) ---

// The true robot driving into a wall: without a bumper the step is made and the recovery's collision;
// with one the step is not made (the pose stays), the bump is counted, and the robot still senses.
TEST(BumpSensing, TheBumperStopsTheRobotWhereItIs) {
  const Scenario scenario = KidnappedAt(Pose(10.0, 29.0, kPi / 2));  // facing the top hall's north wall
  const PlannerConfig config;
  const RecoveryWorld world(scenario, config, 1);
  const Control forward(world.motion().params().v_max_mps, 0.0);
  for (const bool bumper : {false, true}) {
    RobotState robot{*scenario.kidnap, 0};
    RecoveryRecord rec;
    std::vector<LandmarkObservation> z;
    StepOutcome outcome = StepOutcome::kMoved;
    Pose last = robot.truth;
    int steps = 0;
    for (; steps < 200 && outcome == StepOutcome::kMoved; ++steps) {
      last = robot.truth;
      outcome = ExecuteOnTrueRobot(world, 1, forward, &robot, &rec, &z, bumper);
    }
    ASSERT_LT(steps, 200) << "the robot must reach the wall";
    EXPECT_GT(steps, 5);
    EXPECT_EQ(robot.step, steps);
    if (!bumper) {
      EXPECT_EQ(outcome, StepOutcome::kCollided);
      EXPECT_TRUE(rec.collided);
      EXPECT_EQ(rec.bumps, 0);
      EXPECT_FALSE(world.models().IsFree(robot.truth));
    } else {
      EXPECT_EQ(outcome, StepOutcome::kBumped);
      EXPECT_FALSE(rec.collided);
      EXPECT_EQ(rec.bumps, 1);
      EXPECT_EQ(robot.truth, last);  // not moved
      EXPECT_TRUE(world.models().IsFree(robot.truth));
      EXPECT_FALSE(z.empty());  // landmark 22 at (10.5, 28.5) is in view
      EXPECT_EQ(ExecuteOnTrueRobot(world, 1, forward, &robot, &rec, &z, true), StepOutcome::kBumped);
      EXPECT_EQ(rec.bumps, 2);
    }
  }
}

// An exploratory drive towards a wall: without a bumper the hypothesis in front of the wall is a risk
// (its robot would collide) and the drive tells nothing about the other; with one, where the
// hypothesis bumps is an outcome the robot senses, so the drive tells the two apart (ln 2) at no risk.
TEST(BumpSensing, ExplorationCountsABumpAsInformation) {
  const CollisionMap map(World{Bounds{0, 20, 0, 8}, {Rect(9.9, 0, 10.1, 8)}});
  const UnicycleModel motion{UnicycleParams{}};
  const LandmarkSensor sensor({{1, Vec2(18, 7)}}, SensorWithRange(1.0), map);
  const Models models{&map, &motion, &sensor, 0.2};
  Mat3 c = Mat3::Zero();
  c.diagonal() << 1e-4, 1e-4, 1e-4;
  std::vector<Mode> modes(2);
  modes[0].g = Gaussian{Pose(9.2, 4, 0), c};  // 0.5 m from the divider, facing it
  modes[1].g = Gaussian{Pose(3.0, 4, 0), c};  // open space ahead
  modes[0].weight = modes[1].weight = 0.5;
  modes[1].label = 1;
  const GaussianMixture belief(modes);
  ExplorationParams xp;
  xp.turns_rad = {0.0};
  xp.drives_m = {1.0};
  const MeasurementUpdateParams mp;
  const ExplorationChoice blind = ChooseExplorationMotion(belief, models, xp, mp);
  ASSERT_EQ(blind.motions.size(), 1u);
  EXPECT_NEAR(blind.motions[0].risk, 0.5, 1e-12);
  EXPECT_NEAR(blind.motions[0].information, 0.0, 1e-12);
  EXPECT_FALSE(blind.admissible);
  xp.bump_sensing = true;
  const ExplorationChoice bump = ChooseExplorationMotion(belief, models, xp, mp);
  EXPECT_NEAR(bump.motions[0].risk, 0.0, 1e-12);
  EXPECT_NEAR(bump.motions[0].bump, 0.5, 1e-12);
  EXPECT_NEAR(bump.motions[0].information, std::log(2.0), 1e-12);
  EXPECT_TRUE(bump.admissible);
  EXPECT_EQ(bump.best, 0);
  // Longer drives: 0.25, 0.5, 1 m, then doubling up to max_drive_m.
  ExplorationParams longer;
  longer.max_drive_m = 4.0;
  EXPECT_EQ(ExplorationDrives(longer), (std::vector<double>{0.25, 0.5, 1.0, 2.0, 4.0}));
  EXPECT_EQ(ExplorationDrives(ExplorationParams{}), (std::vector<double>{0.25, 0.5, 1.0}));
}

// Recoveries with the robot's bumper (the default planner on six_corridor) on seeds 1..n of the scenarios scenario_of(seed) makes: none
// wrong, none collided (and, with must_explore, each made exploratory motions); returns how many were correct.
int CorrectWithBumper(const std::function<Scenario(std::uint64_t)>& scenario_of, int n, const std::string& what,
                      bool must_explore = false) {
  const PlannerConfig config = Preset("nbm3p", {}, /*bumper=*/true);
  const TbbExecutor ex(2);
  int correct = 0;
  for (int seed = 1; seed <= n; ++seed) {
    const RecoveryRecord r = RunRecovery(scenario_of(seed), config, seed, ex);
    Print(what + " (bumper)", r);
    EXPECT_FALSE(r.wrong_localization) << seed;
    EXPECT_FALSE(r.collided) << seed;
    if (must_explore) {
      EXPECT_GT(r.exploration_motions, 0) << seed;
    }
    correct += r.correct;
  }
  return correct;
}

// Issue 8's top-hall kidnap (10, 29, 0): one landmark in view, every pose on a circle around each of
// its look-alikes explains it. Without a bumper no planner can localize it without accepting a
// collision risk of 74-87% (profiles/ALGORITHMS.md); with one, driving along the hall until the robot
// sees the next landmark or bumps tells the hypotheses apart. At least 9 of 10 seeds localize
// correctly, and none wrongly.
TEST(BumpSensing, TopHallKidnapLocalizes) {
  const Scenario scenario = KidnappedAt(Pose(10.0, 29.0, 0.0));
  const int n = Seeds(10, 2);
  const int correct = CorrectWithBumper([&](std::uint64_t) { return scenario; }, n, "top hall");
  EXPECT_GE(correct, n - n / 10) << "of " << n;
}

// The blind east-hall kidnap (25, 28.5, 3.14): no landmark in view, thousands of equally likely
// samples. With a bumper the exploration needs no risk bound, and the recovery localizes correctly on
// at least 9 of 10 seeds, never wrongly (the look-alike images of the world's half turn stay until the
// data single one out: gmm.prune_rule = unexplained).
TEST(BumpSensing, EastHallBlindKidnapLocalizes) {
  const Scenario scenario = KidnappedAt(Pose(25.0, 28.5, 3.14));
  const int n = Seeds(10, 2);
  const int correct = CorrectWithBumper([&](std::uint64_t) { return scenario; }, n, "east hall", true);
  EXPECT_GE(correct, n - n / 10) << "of " << n;
}

// Recoveries from 20 random kidnap poses (the seeds' kidnap streams, blind and single-landmark poses
// included) with a bumper: at least 19 localize correctly, none wrongly.
TEST(BumpSensing, RandomKidnapPosesLocalize) {
  const int n = Seeds(20, 3);
  const int correct = CorrectWithBumper(RandomlyKidnapped, n, "random kidnap");
  std::cout << "random kidnap poses with a bumper: " << correct << " correct of " << n << "\n";
  // The rate is the release suite's (20 seeds). The sanitizer build's 3 seeds check memory, undefined
  // behaviour, no wrong localization and no collision; seed 1's pose ends honestly (unsolvable).
  if (!SanitizedBuild()) {
    EXPECT_GE(correct, n - n / 20) << "of " << n;
  }
}

}  // namespace
