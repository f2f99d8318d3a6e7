// The optimal bound of issue 21 (planning/oracle.hpp), its record (sim/oracle_bound.hpp) and its
// witness, the `oracle` planner (planning/oracle_planner.hpp).
#include <gtest/gtest.h>

#include "sanitized.hpp"

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "m3p/planning/oracle.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/oracle_bound.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

// Two look-alike corridors along x (baselines_test's): 1.6 m wide, the same landmark (ID 1) at their
// west ends, a landmark of ID 2 at x = 16 in the southern one only.
Scenario TwoCorridors() {
  Scenario s = test::SixCorridor();
  s.name = "two_corridors";
  s.world.bounds = {0.0, 20.0, 0.0, 8.0};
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

Gaussian At(const Pose& p) {
  Mat3 cov = Mat3::Zero();
  cov.diagonal() << 0.01, 0.01, 0.001;
  return Gaussian{p, cov};
}

GaussianMixture TwoHypotheses() {
  std::vector<Mode> modes(2);
  modes[0].g = At(Pose(2.0, 2.0, 0.0));
  modes[1].g = At(Pose(2.0, 6.0, 0.0));
  modes[0].weight = modes[1].weight = 0.5;
  modes[0].label = 0;
  modes[1].label = 1;
  return GaussianMixture(modes);
}

// The truth in the southern corridor first sees landmark 2 (range 2 m) from x = 14, 12 m of straight
// driving east; the northern hypothesis, there at (14, 6), cannot explain it. Nothing nearer tells the
// corridors apart (the west ends look alike), so the bound, exact for one wrong mode, is 12 m; the
// lattice samples x = 14 at both cell sizes.
TEST(Oracle, TheContradictingPlaceOfTwoLookAlikeCorridorsIsTwelveMetresAway) {
  const Scenario sc = TwoCorridors();
  const PlannerConfig config = MakePlannerConfig("nbm3p", {}, "test");
  const RecoveryWorld world(sc, config, 1);
  const OracleRules rules = OracleRulesOf(EffectiveConfig(sc, config));
  const Gaussian right = At(Pose(2.0, 2.0, 0.0));
  for (double step : {0.25, 0.5}) {
    OracleParams p = config.oracle;
    p.step_m = step;
    const OracleResult r = ComputeOracle(world.models(), p, rules, Pose(2.0, 2.0, 0.0), {At(Pose(2.0, 6.0, 0.0))}, &right);
    EXPECT_EQ(r.status, "exact") << step;
    EXPECT_TRUE(r.exact);
    EXPECT_NEAR(r.distance_m, 12.0, 1e-9) << step;
    ASSERT_EQ(r.mode_distance_m.size(), 1u);
    EXPECT_NEAR(r.mode_distance_m[0], 12.0, 1e-9);
    ASSERT_FALSE(r.path.empty());
    EXPECT_NEAR(r.path.back().rel[0], 12.0, 1e-9);  // straight ahead
    EXPECT_NEAR(r.path.back().rel[1], 0.0, 1e-9);
    EXPECT_NEAR(r.path_length_m, 12.0, 1e-9);
  }
  // The same hypothesis as the right one is nothing to contradict; a twin with no landmark of its own
  // anywhere (the unique landmark removed) is indistinguishable.
  const OracleResult none = ComputeOracle(world.models(), config.oracle, rules, Pose(2.0, 2.0, 0.0), {}, &right);
  EXPECT_EQ(none.status, "no_wrong_modes");
  EXPECT_EQ(none.distance_m, 0.0);
  Scenario twins = sc;
  twins.landmarks.pop_back();
  const RecoveryWorld twin_world(twins, config, 1);
  const OracleResult twin =
      ComputeOracle(twin_world.models(), config.oracle, rules, Pose(2.0, 2.0, 0.0), {At(Pose(2.0, 6.0, 0.0))}, &right);
  EXPECT_EQ(twin.status, "indistinguishable");
  EXPECT_TRUE(std::isnan(twin.distance_m));
}

// The witness localizes in about the bound (the first step that sees landmark 2 prunes the northern
// mode), and the planners that do not know the truth need at least as much.
TEST(Oracle, TheWitnessLocalizesAtTheBoundInTheTwoCorridors) {
  const Scenario sc = TwoCorridors();
  for (const char* planner : {"oracle", "nearest_informative", "nbm3p"}) {
    const PlannerConfig config = MakePlannerConfig(planner, {}, "test");
    const RecoveryWorld world(sc, config, 1);
    RobotState robot{*sc.kidnap, 0};
    const GaussianMixture start = TwoHypotheses();
    const RecoveryRecord r = Recover(world, config, 1, Serial(), nullptr, &robot, 3000, nullptr, &start);
    EXPECT_EQ(r.oracle_status, "exact") << planner;
    EXPECT_NEAR(r.oracle_distance_m, 12.0, 1e-9) << planner;
    EXPECT_EQ(r.oracle_wrong_modes, 1) << planner;
    ASSERT_TRUE(r.correct) << planner << ": " << r.termination;
    EXPECT_GE(r.distance_m, 12.0 - 0.1) << planner;
    ASSERT_TRUE(r.competitive_ratio.has_value()) << planner;
    EXPECT_NEAR(*r.competitive_ratio, r.distance_m / 12.0, 1e-12);
    ASSERT_TRUE(r.competitive_ratio_dudek.has_value());  // k - 1 = 1: the same ratio
    EXPECT_NEAR(*r.competitive_ratio_dudek, *r.competitive_ratio, 1e-12);
    if (std::string(planner) == "oracle") {
      EXPECT_LE(r.distance_m, 12.0 + 0.5) << "the witness should localize at the bound";
      for (const ReplanRecord& p : r.replans) EXPECT_EQ(p.kind, "oracle");
    }
  }
}

// Only the generated belief: the bound, for the paper's pose and a few random kidnaps.
RecoveryRecord Generated(const KidnapSpec& kidnap, std::uint64_t seed, const std::vector<std::pair<std::string, std::string>>& set) {
  const PlannerConfig config = MakePlannerConfig("nbm3p", set, "test");
  const Scenario sc = WithKidnap(test::SixCorridor(), kidnap, seed);
  const RecoveryWorld world(sc, config, seed);
  RobotState robot{*sc.kidnap, 0};
  return Recover(world, config, seed, Serial(), nullptr, &robot, 0);
}

KidnapSpec Random() {
  KidnapSpec k;
  k.kind = KidnapSpec::Kind::kRandomSeeing;
  return k;
}

// The exact tour visits every mode's contradicting set, so it is at least the farthest single one;
// disabled, nothing is recorded.
TEST(Oracle, TheExactTourIsAtLeastTheBound) {
  int exact = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const KidnapSpec k = seed == 1 ? KidnapSpec{} : Random();
    const RecoveryRecord a = Generated(k, seed, {});
    const RecoveryRecord b = Generated(k, seed, {{"oracle.max_exact_modes", "0"}});
    ASSERT_TRUE(a.oracle_computed);
    EXPECT_EQ(a.oracle_wrong_modes, b.oracle_wrong_modes);
    if (a.oracle_status == "no_wrong_modes") continue;
    EXPECT_FALSE(b.oracle_exact) << seed;
    ASSERT_TRUE(std::isfinite(b.oracle_distance_m)) << seed << " " << b.oracle_status;
    if (a.oracle_exact) {
      ++exact;
      EXPECT_GE(a.oracle_distance_m, b.oracle_distance_m - 1e-9) << seed;
    } else {
      EXPECT_EQ(a.oracle_distance_m, b.oracle_distance_m) << seed;  // beyond max_exact_modes: the bound
    }
    EXPECT_LT(a.oracle_compute_s, 5.0) << seed;
  }
  EXPECT_GE(exact, 1);  // the paper's pose: 5 wrong modes
  const RecoveryRecord off = Generated(KidnapSpec{}, 1, {{"oracle.enabled", "false"}});
  EXPECT_FALSE(off.oracle_computed);
  EXPECT_TRUE(std::isnan(off.oracle_distance_m));
}

// Over many trials no planner localizes correctly in less travel than the bound. The bound is a
// lattice distance: a continuous path can be shorter by the 16-connected lattice's stretch (at most
// 1.0275) and by up to a cell where it meets the contradicting region (the region's boundary is
// sampled at the cells); hence the tolerance.
TEST(Oracle, NoPlannerLocalizesCorrectlyInLessThanTheBound) {
  const bool sanitized = SanitizedBuild();
  const std::uint64_t seeds = sanitized ? 2 : 10;
  int checked = 0;
  for (const char* planner : {"nbm3p", "nearest_informative", "random", "pomcp", "mlh", "entropy_greedy"}) {
    for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
      for (bool paper : {true, false}) {
        const PlannerConfig config = MakePlannerConfig(planner, {{"execution.max_steps", "2500"}}, "test");
        const Scenario sc = WithKidnap(test::SixCorridor(), paper ? KidnapSpec{} : Random(), seed);
        const RecoveryWorld world(sc, config, seed);
        const RecoveryRecord r = RunRecovery(world, config, seed, Serial());
        if (!r.correct || !std::isfinite(r.oracle_distance_m)) continue;
        ++checked;
        const double tolerance_m = r.oracle_distance_m * (1.0 - 1.0 / 1.0275) + 2.0 * config.oracle.step_m;
        EXPECT_GE(r.distance_m, r.oracle_distance_m - tolerance_m)
            << planner << " seed " << seed << (paper ? " paper pose" : " random kidnap") << ": bound "
            << r.oracle_status << " " << r.oracle_distance_m << " m";
      }
    }
  }
  EXPECT_GE(checked, static_cast<int>(seeds) * 6);
}

}  // namespace
}  // namespace m3p
