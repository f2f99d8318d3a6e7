// The generated office worlds (`office:SEED`, issue 23): valid, deterministic and varied over seeds,
// connected for the robot's disk (start, goal and kidnap pose in one free region), bad specs are
// one-line input errors, and a recovery runs end to end on one of them.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <set>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/office.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {
namespace {

bool SameWorld(const Scenario& a, const Scenario& b) {
  if (a.landmarks.size() != b.landmarks.size() || a.world.obstacles.size() != b.world.obstacles.size()) return false;
  for (std::size_t i = 0; i < a.landmarks.size(); ++i)
    if (a.landmarks[i].id != b.landmarks[i].id || a.landmarks[i].position != b.landmarks[i].position) return false;
  for (std::size_t i = 0; i < a.world.obstacles.size(); ++i)
    if (a.world.obstacles[i].vertices != b.world.obstacles[i].vertices) return false;
  return *a.kidnap == *b.kidnap && *a.start == *b.start && *a.goal == *b.goal &&
         a.sensor.range_m == b.sensor.range_m;
}

TEST(OfficeWorld, ValidDeterministicAndDifferentPerSeed) {
  std::vector<Scenario> worlds;
  for (int seed = 1; seed <= 60; ++seed) {
    SCOPED_TRACE(seed);
    const std::string spec = "office:" + std::to_string(seed);
    const Scenario s = LoadScenario(spec);  // GenerateOfficeScenario validates, the kidnap pose required
    EXPECT_EQ(s.name, spec);
    EXPECT_TRUE(s.robot_bumper);
    EXPECT_TRUE(SameWorld(s, LoadScenario(spec)));
    for (const Scenario& other : worlds) EXPECT_FALSE(SameWorld(s, other)) << other.name;
    worlds.push_back(s);
  }
  const Scenario no_bumper = LoadScenario("office:7,bumper=0");
  EXPECT_EQ(no_bumper.name, "office:7,bumper=0");
  EXPECT_FALSE(no_bumper.robot_bumper);
  EXPECT_TRUE(SameWorld(no_bumper, worlds[6]));
  EXPECT_EQ(LoadScenario("office:7,bumper=1").name, "office:7");
}

// What the generator promises to vary: the sensor range, the number of rooms and corridors, and
// look-alike groups (IDs that recur) in every world, of different sizes across worlds.
TEST(OfficeWorld, WorldsVaryAndEveryOneHasLookAlikes) {
  std::set<double> ranges;
  std::set<std::size_t> obstacle_counts;
  std::set<int> largest_group;
  std::set<long> heights;
  for (int seed = 1; seed <= 60; ++seed) {
    const Scenario s = LoadScenario("office:" + std::to_string(seed));
    ranges.insert(s.sensor.range_m);
    obstacle_counts.insert(s.world.obstacles.size());
    heights.insert(std::lround(s.world.bounds.y_max));
    std::map<int, int> per_id;
    for (const Landmark& l : s.landmarks) ++per_id[l.id];
    int largest = 0;
    for (const auto& [id, n] : per_id) largest = std::max(largest, n);
    EXPECT_GE(largest, 3) << s.name << ": no look-alike group";
    largest_group.insert(largest);
    EXPECT_GE(s.sensor.range_m, 1.6 - 1e-9);
    EXPECT_LE(s.sensor.range_m, 3.0 + 1e-9);
  }
  EXPECT_GE(ranges.size(), 8u);
  EXPECT_GE(obstacle_counts.size(), 10u);
  EXPECT_GE(largest_group.size(), 5u);
  EXPECT_GE(heights.size(), 5u);  // 1, 2 and 3 corridors, rows of different depths
}

// Start, goal and kidnap pose lie in one region that the robot's disk can sweep: a flood fill over a
// 0.1 m grid of disk-free centres (the narrowest door leaves a band of about 0.3 m for the centre).
TEST(OfficeWorld, StartGoalAndKidnapAreConnectedForTheRobot) {
  for (int seed = 1; seed <= 12; ++seed) {
    const Scenario s = LoadScenario("office:" + std::to_string(seed));
    SCOPED_TRACE(s.name);
    const CollisionMap map(s.world);
    const double h = 0.1, radius = s.robot_radius_m + 0.1;
    const Bounds& b = s.world.bounds;
    const int nx = static_cast<int>((b.x_max - b.x_min) / h), ny = static_cast<int>((b.y_max - b.y_min) / h);
    auto centre = [&](int ix, int iy) { return Vec2(b.x_min + (ix + 0.5) * h, b.y_min + (iy + 0.5) * h); };
    std::vector<char> free(static_cast<std::size_t>(nx) * ny), seen(free.size(), 0);
    for (int iy = 0; iy < ny; ++iy)
      for (int ix = 0; ix < nx; ++ix) free[iy * nx + ix] = map.IsDiskFree(centre(ix, iy), radius) ? 1 : 0;
    auto cell = [&](const Pose& p) {
      int ix = static_cast<int>((p[0] - b.x_min) / h), iy = static_cast<int>((p[1] - b.y_min) / h);
      return iy * nx + ix;
    };
    const int start = cell(*s.start);
    ASSERT_TRUE(free[start]);
    std::queue<int> q;
    q.push(start);
    seen[start] = 1;
    while (!q.empty()) {
      const int c = q.front();
      q.pop();
      const int ix = c % nx, iy = c / nx;
      const int next[4][2] = {{ix + 1, iy}, {ix - 1, iy}, {ix, iy + 1}, {ix, iy - 1}};
      for (const auto& n : next) {
        if (n[0] < 0 || n[1] < 0 || n[0] >= nx || n[1] >= ny) continue;
        const int k = n[1] * nx + n[0];
        if (free[k] && !seen[k]) {
          seen[k] = 1;
          q.push(k);
        }
      }
    }
    EXPECT_TRUE(seen[cell(*s.goal)]) << "goal unreachable";
    EXPECT_TRUE(seen[cell(*s.kidnap)]) << "kidnap pose unreachable";
    std::size_t reached = 0, total = 0;
    for (std::size_t k = 0; k < free.size(); ++k) {
      total += free[k];
      reached += seen[k];
    }
    EXPECT_EQ(reached, total) << "the free space has more than one region";
  }
}

TEST(OfficeWorld, BadSpecsAreInputErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"office:", "office.SEED"},        {"office:x", "office.SEED"},
      {"office:-1", "office.SEED"},      {"office:1,colour=red", "office.colour"},
      {"office:1,bumper=2", "office.bumper"}, {"office:1,bumper=1,bumper=0", "office.bumper"},
      {"office:1,bumper", "office"},
  };
  for (const auto& [spec, field] : cases) {
    SCOPED_TRACE(spec);
    try {
      (void)LoadScenario(spec);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(spec), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

// One world end to end: NBM3P localizes the robot kidnapped to office:6's pose (it needs to move:
// Algorithm 1 leaves several modes there).
TEST(OfficeWorld, RecoveryLocalizesInOfficeSix) {
  const Scenario s = LoadScenario("office:6");
  const PlannerConfig config;
  const TbbExecutor executor(2);
  const RecoveryRecord r = RunRecovery(s, config, 1, executor);
  EXPECT_GT(r.initial_modes, 1);
  EXPECT_EQ(r.termination, "localized");
  EXPECT_TRUE(r.correct);
  EXPECT_FALSE(r.collided);
}

}  // namespace
}  // namespace m3p
