// The paper's whole simulation on the 6-corridor world: FIRM from S, kidnapping, lost detection,
// NBM3P recovery, rejoining the roadmap, FIRM to G.

#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/mission.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::SixCorridor;

// The acceptance test: at least 9 of 10 seeds reach the goal without collision, the kidnapping is
// detected within a few steps, and NBM3P localizes the robot to the true corridor on the way.
TEST(Mission, ReachesTheGoalOnSixCorridor) {
  const PlannerConfig config;
  const FirmParams firm;
  const TbbExecutor ex(2);
  int good = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const RecoveryWorld world(SixCorridor(), config, seed);
    const MissionRecord m = RunMission(world, config, firm, MissionParams{}, seed, ex);
    const int delay = m.lost_detected_at_step - m.kidnapped_at_step;
    std::cout << "seed " << seed << ": " << m.termination << ", " << m.steps << " steps, kidnapped at "
              << m.kidnapped_at_step << ", detected " << delay << " steps later, modes " << m.recovery.initial_modes
              << " -> " << (m.recovered ? 1 : -1) << ", roadmap " << m.roadmap_nodes << " nodes in "
              << m.roadmap_build_s << " s\n";
    EXPECT_FALSE(m.collided) << "seed " << seed;
    ASSERT_GE(m.kidnapped_at_step, 0) << "seed " << seed;
    ASSERT_GE(m.lost_detected_at_step, m.kidnapped_at_step) << "seed " << seed;
    EXPECT_LE(delay, 5) << "seed " << seed;
    if (m.reached_goal && !m.collided && m.recovery_correct) ++good;
    // The timeline tells the paper's story: FIRM, lost, NBM3P, FIRM.
    ASSERT_EQ(m.timeline.size(), 4u);
    EXPECT_EQ(m.timeline[0].name, "firm");
    EXPECT_EQ(m.timeline[1].name, "lost");
    EXPECT_EQ(m.timeline[2].name, "nbm3p");
    EXPECT_EQ(m.timeline[3].name, "firm");
    EXPECT_EQ(m.timeline[3].end_step, m.steps);
  }
  EXPECT_GE(good, 9);
}

// A mission is a function of its seed whatever the thread count, roadmap Monte Carlo included.
TEST(Mission, IdenticalAtOneAndTwoThreads) {
  const PlannerConfig config;
  const FirmParams firm;
  const std::uint64_t seed = 4;
  const RecoveryWorld world(SixCorridor(), config, seed);
  const MissionRecord a = RunMission(world, config, firm, MissionParams{}, seed, Serial());
  const TbbExecutor ex(2);
  const MissionRecord b = RunMission(world, config, firm, MissionParams{}, seed, ex);
  EXPECT_EQ(a.true_path, b.true_path);
  EXPECT_EQ(a.initial_policy_nodes, b.initial_policy_nodes);
  EXPECT_EQ(a.final_policy_nodes, b.final_policy_nodes);
  EXPECT_EQ(a.kidnapped_at_step, b.kidnapped_at_step);
  EXPECT_EQ(a.lost_detected_at_step, b.lost_detected_at_step);
  EXPECT_EQ(a.recovery.mode_history, b.recovery.mode_history);
  EXPECT_EQ(a.roadmap_edges, b.roadmap_edges);
}

// The offline phase runs once: a saved roadmap, loaded back, gives the same mission as building it.
TEST(Mission, SavedRoadmapReproducesTheMission) {
  const PlannerConfig config;
  const FirmParams firm;
  const std::uint64_t seed = 8;
  const TbbExecutor ex(2);
  const RecoveryWorld world(SixCorridor(), config, seed);
  FirmRoadmap offline;
  const MissionRecord built = RunMission(world, config, firm, MissionParams{}, seed, ex, nullptr, nullptr, &offline);
  const std::string path =
      (std::filesystem::temp_directory_path() / ("m3p_roadmap_" + std::to_string(::getpid()) + ".json")).string();
  SaveFirmRoadmap(offline, path, SixCorridor());
  const FirmRoadmap loaded = LoadFirmRoadmap(path);
  std::filesystem::remove(path);
  const MissionRecord again = RunMission(world, config, firm, MissionParams{}, seed, ex, nullptr, &loaded);
  EXPECT_TRUE(again.roadmap_loaded);
  EXPECT_EQ(again.true_path, built.true_path);
  EXPECT_EQ(again.initial_policy_nodes, built.initial_policy_nodes);
  EXPECT_TRUE(again.reached_goal);
}

// Without a kidnapping, FIRM alone takes the robot from S to G.
TEST(Mission, FirmAloneReachesTheGoal) {
  const PlannerConfig config;
  const FirmParams firm;
  MissionParams params;
  params.kidnap = false;
  const TbbExecutor ex(2);
  const RecoveryWorld world(SixCorridor(), config, 2);
  const MissionRecord m = RunMission(world, config, firm, params, 2, ex);
  EXPECT_TRUE(m.reached_goal);
  EXPECT_EQ(m.kidnapped_at_step, -1);
  EXPECT_EQ(m.lost_detected_at_step, -1) << "false alarm of the lost detector";
  EXPECT_LT(m.goal_error_m, firm.funnel_position_m + 0.05);
}

}  // namespace
