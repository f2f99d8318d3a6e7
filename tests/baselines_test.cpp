// The active-localization baselines of issue 21 (planning/greedy_localization.hpp) and the search
// they share (planning/local_search.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/local_search.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "m3p/sim/registry.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

// Two look-alike corridors along x, 1.6 m wide, with the same landmark (ID 1) at their west ends and
// a landmark of ID 2 at x = 16 in the southern one only; two hypotheses at (2, y_c, 0) in each.
Scenario TwoCorridors() {
  Scenario s = test::SixCorridor();  // models and sensor of the paper's world
  s.name = "two_corridors";
  s.world.bounds = {0.0, 20.0, 0.0, 8.0};
  s.world.obstacles.clear();
  auto rect = [](const char* name, double x0, double y0, double x1, double y1) {
    Polygon p;
    p.name = name;
    p.vertices = {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
    return p;
  };
  s.world.obstacles = {rect("south", 0.0, 0.0, 20.0, 1.2), rect("middle", 0.0, 2.8, 20.0, 5.2),
                       rect("north", 0.0, 6.8, 20.0, 8.0)};
  s.landmarks = {{1, Vec2(0.5, 2.0)}, {1, Vec2(0.5, 6.0)}, {2, Vec2(16.0, 2.0)}};
  s.start.reset();
  s.goal.reset();
  s.kidnap = Pose(2.0, 2.0, 0.0);
  s.kidnap_trigger.reset();
  return s;
}

GaussianMixture TwoHypotheses() {
  std::vector<Mode> modes(2);
  Mat3 cov = Mat3::Zero();
  cov.diagonal() << 0.01, 0.01, 0.001;
  modes[0].g = Gaussian{Pose(2.0, 2.0, 0.0), cov};
  modes[1].g = Gaussian{Pose(2.0, 6.0, 0.0), cov};
  modes[0].weight = modes[1].weight = 0.5;
  modes[0].label = 0;
  modes[1].label = 1;
  return GaussianMixture(modes);
}

// The first place that tells the corridors apart is where the southern hypothesis is certain to see
// landmark 2: 2 m of range minus the visibility margin short of it, so between 16 - 2 - 2 = 12 m and
// 16 - 2 - 2 + 0.5 m of straight driving from x = 2.
TEST(LocalSearch, TheNearestInformativePlaceIsWhereOneHypothesisSeesTheUniqueLandmark) {
  const Scenario sc = TwoCorridors();
  const PlannerConfig config = MakePlannerConfig("nbm3p", {}, "test");
  const RecoveryWorld world(sc, config, 1);
  const LocalSearchResult s = SearchLocalPaths(TwoHypotheses(), world.models(), config.local_search,
                                               config.gmm.measurement, 0.05, false, Serial());
  int first = -1;
  for (std::size_t n = 0; n < s.nodes.size() && first < 0; ++n)
    if (s.nodes[n].groups > 1) first = static_cast<int>(n);
  ASSERT_GE(first, 0);
  const LocalNode& node = s.nodes[first];
  EXPECT_NEAR(node.rel[1], 0.0, 1e-9);  // straight ahead
  EXPECT_GE(node.length_m, 11.5);
  EXPECT_LE(node.length_m, 12.5 + 1e-9);
  EXPECT_NEAR(node.expected_entropy, 0.0, 1e-12);  // seeing it or not leaves one hypothesis
  EXPECT_NEAR(s.entropy_now, std::log(2.0), 1e-12);
  EXPECT_NEAR(node.risk, 0.0, 1e-12);
  // Its controls drive the noise-free robot there.
  const std::vector<Control> u = LocalPathControls(s, first, world.motion().params());
  Pose x = TwoHypotheses()[0].g.mean;
  for (const Control& c : u) x = world.motion().Propagate(x, c);
  EXPECT_NEAR(x[0], 2.0 + node.rel[0], 1e-9);
  EXPECT_NEAR(x[1], 2.0, 1e-9);
}

// A path on which a hypothesis would collide is a risk without a bumper (pruned above the bound) and
// an outcome with one (the path ends at the bump).
TEST(LocalSearch, CollisionsAreRisksWithoutABumperAndOutcomesWithOne) {
  const Scenario sc = TwoCorridors();
  const PlannerConfig config = MakePlannerConfig("nbm3p", {}, "test");
  const RecoveryWorld world(sc, config, 1);
  GaussianMixture belief = TwoHypotheses();
  belief.mutable_modes()[1].g.mean = Pose(17.0, 6.0, 0.0);  // the northern one near its corridor's east end
  for (bool bumper : {false, true}) {
    const LocalSearchResult s =
        SearchLocalPaths(belief, world.models(), config.local_search, config.gmm.measurement, 0.05, bumper, Serial());
    EXPECT_GT(s.nodes.size(), 20u);  // the search went on where both hypotheses are free (west)
    double farthest_east = 0.0;
    for (const LocalNode& n : s.nodes) {
      EXPECT_LE(n.risk, 0.05 + 1e-12);
      if (std::abs(n.rel[1]) < 1e-9) farthest_east = std::max(farthest_east, n.rel[0]);
    }
    // The northern hypothesis meets the east wall after about 2.4 m: without a bumper no path goes
    // beyond (its collision would be a risk of 0.5), with one the bump ends the path there.
    EXPECT_LT(farthest_east, 3.0) << "bumper " << bumper;
  }
}

// Every baseline is a function of the seed, whatever the threads; each localizes at the paper's pose.
TEST(Baselines, LocalizeAtThePaperPoseAndAreDeterministic) {
  for (const char* planner : {"mlh", "nearest_informative", "entropy_greedy", "pomcp"}) {
    const PlannerConfig config = MakePlannerConfig(planner, {}, "test");
    const RecoveryWorld world(test::SixCorridor(), config, 2);
    const TbbExecutor two(2);
    const RecoveryRecord a = RunRecovery(world, config, 2, Serial());
    const RecoveryRecord b = RunRecovery(world, config, 2, two);
    EXPECT_TRUE(a.correct) << planner << ": " << a.termination;
    EXPECT_EQ(a.steps, b.steps) << planner;
    EXPECT_EQ(a.distance_m, b.distance_m) << planner;
    EXPECT_EQ(a.final_true_pose, b.final_true_pose) << planner;
    EXPECT_EQ(a.replans.size(), b.replans.size()) << planner;
    for (const ReplanRecord& r : a.replans) EXPECT_EQ(r.kind, planner == std::string("mlh") ? "nbm3p" : planner);
  }
}

// The random walk draws its motions from the seed's stream: the same motions with any threads, other
// motions on another seed, and every one within the risk bound.
TEST(Baselines, TheRandomWalkIsRandomButRepeatable) {
  const PlannerConfig config = MakePlannerConfig("random_walk", {{"execution.max_steps", "300"}}, "test");
  const RecoveryWorld world(test::SixCorridor(), config, 3);
  const TbbExecutor two(2);
  const RecoveryRecord a = RunRecovery(world, config, 3, Serial());
  const RecoveryRecord b = RunRecovery(world, config, 3, two);
  const RecoveryRecord c = RunRecovery(world, config, 4, Serial());
  EXPECT_EQ(a.final_true_pose, b.final_true_pose);
  EXPECT_NE(a.final_true_pose, c.final_true_pose);
  ASSERT_FALSE(a.replans.empty());
  for (const ReplanRecord& r : a.replans) {
    EXPECT_EQ(r.kind, "random_walk");
    EXPECT_LE(r.chosen_risk, config.exploration.max_collision_risk + 1e-12);
  }
  EXPECT_GT(a.exploration_motions, 1);
}

// POMCP (planning/pomcp.hpp) on the two look-alike corridors: the only place that tells them apart is
// 12 m east (the oracle's known answer, oracle_test); POMCP gets there by its macro-action and
// localizes correctly, in at most a third more than the bound. With its macro-actions off, a goal-only
// reward and a tree of 2 primitives (at most 8 m), no simulation reaches a reward: every root action's
// value is its cost alone, and the choice is the cheapest primitive, which cannot be informative yet.
TEST(Pomcp, TellsTheLookAlikeCorridorsApartByTheirUniqueLandmark) {
  const Scenario sc = TwoCorridors();
  for (bool bumper : {false, true}) {
    const PlannerConfig config =
        MakePlannerConfig("pomcp", {{"execution.bumper", bumper ? "true" : "false"}}, "test");
    const RecoveryWorld world(sc, config, 1);
    const GaussianMixture belief = TwoHypotheses();
    RobotState robot{Pose(2.0, 2.0, 0.0), 0};
    const RecoveryRecord r = Recover(world, config, 1, Serial(), nullptr, &robot, 2000, nullptr, &belief);
    EXPECT_TRUE(r.correct) << r.termination;
    EXPECT_FALSE(r.collided);
    EXPECT_GE(r.distance_m, 11.5);
    EXPECT_LE(r.distance_m, 16.0);
    ASSERT_FALSE(r.replans.empty());
    EXPECT_EQ(r.replans[0].kind, "pomcp");
  }
  const PlannerConfig myopic = MakePlannerConfig(
      "pomcp",
      {{"pomcp.macro_actions", "0"}, {"pomcp.elimination_reward", "0"}, {"pomcp.max_depth", "2"},
       {"execution.max_steps", "1"}},
      "test");
  const RecoveryWorld world(sc, myopic, 1);
  const GaussianMixture belief = TwoHypotheses();
  RobotState robot{Pose(2.0, 2.0, 0.0), 0};
  const RecoveryRecord r = Recover(world, myopic, 1, Serial(), nullptr, &robot, 1, nullptr, &belief);
  ASSERT_EQ(r.replans.size(), 1u);
  EXPECT_LT(r.replans[0].best_score, 0.0);  // the cost alone: nothing within reach localizes
  EXPECT_FALSE(r.localized);
}

TEST(Baselines, EveryRegisteredPlannerRunsFromTheCommandLineName) {
  for (const PlannerRegistration& p : RegisteredPlanners()) {
    const PlannerConfig config = MakePlannerConfig(p.name, {}, "test");
    EXPECT_EQ(config.planner, p.name);
    EXPECT_FALSE(p.doc.empty());
    EXPECT_FALSE(p.reference.empty());
  }
}

}  // namespace
}  // namespace m3p
