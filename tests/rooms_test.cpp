// The generated look-alike rooms world (`rooms:K`): valid and deterministic for every K, the same
// observation from the same room-local pose in every room, Algorithm 1 from the kidnap pose finds one
// mode per room, bad specs are one-line input errors, and NBM3P localizes the robot in rooms:8.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {
namespace {

RoomsParams Rooms(int k) {
  RoomsParams p;
  p.rooms = k;
  return p;
}

void ExpectSameScenario(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.name, b.name);
  ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
  for (std::size_t i = 0; i < a.landmarks.size(); ++i) {
    EXPECT_EQ(a.landmarks[i].id, b.landmarks[i].id);
    EXPECT_EQ(a.landmarks[i].position, b.landmarks[i].position);
  }
  ASSERT_EQ(a.world.obstacles.size(), b.world.obstacles.size());
  for (std::size_t i = 0; i < a.world.obstacles.size(); ++i)
    EXPECT_EQ(a.world.obstacles[i].vertices, b.world.obstacles[i].vertices);
  EXPECT_EQ(*a.kidnap, *b.kidnap);
  EXPECT_EQ(*a.start, *b.start);
  EXPECT_EQ(*a.goal, *b.goal);
}

// The noise-free observation from x as a canonical list: sorted by (ID, range).
std::vector<LandmarkObservation> SortedObservation(const LandmarkSensor& sensor, const Pose& x) {
  std::vector<LandmarkObservation> z;
  sensor.Observe(x, &z);
  std::sort(z.begin(), z.end(), [](const LandmarkObservation& a, const LandmarkObservation& b) {
    return a.id != b.id ? a.id < b.id : a.range_m < b.range_m;
  });
  return z;
}

// K from 2 to 256 (every K up to 40, then every 9th, and 255, 256) and a few other shapes: the world
// validates (GenerateRoomsScenario runs ValidateScenario with the kidnap pose required), has the
// documented number of landmarks, puts the mission poses in the documented rooms, and is the same
// world when generated again.
TEST(RoomsWorld, ValidAndDeterministicForEveryK) {
  std::vector<int> ks;
  for (int k = 2; k <= 40; ++k) ks.push_back(k);
  for (int k = 49; k < 255; k += 9) ks.push_back(k);
  ks.push_back(255);
  ks.push_back(256);
  for (int k : ks) {
    SCOPED_TRACE(k);
    RoomsLayout layout;
    const Scenario s = GenerateRoomsScenario(Rooms(k), &layout);
    EXPECT_EQ(s.name, "rooms:" + std::to_string(k));
    EXPECT_EQ(static_cast<int>(layout.room_frames.size()), k);
    EXPECT_GE(layout.rows * layout.cols, k);
    EXPECT_LT((layout.rows - 1) * layout.cols, k);  // no empty row
    EXPECT_EQ(s.landmarks.size(), static_cast<std::size_t>(k * layout.room_landmarks) + layout.unique_landmarks.size());
    EXPECT_GE(layout.unique_landmarks.size(), 2u);
    EXPECT_EQ(layout.kidnap_room, k / 2);
    EXPECT_TRUE(RoomToWorld(layout.room_frames[k / 2], layout.kidnap_local).isApprox(*s.kidnap));
    // IDs: 1..9 in the rooms, distinct IDs above 1000 in the corridors.
    std::vector<int> unique_ids;
    for (int l : layout.unique_landmarks) unique_ids.push_back(s.landmarks[l].id);
    std::sort(unique_ids.begin(), unique_ids.end());
    EXPECT_TRUE(std::adjacent_find(unique_ids.begin(), unique_ids.end()) == unique_ids.end());
    EXPECT_GT(unique_ids.front(), 1000);
    if (k == 2 || k == 37 || k == 256 || k == 94) ExpectSameScenario(s, LoadScenario("rooms:" + std::to_string(k)));
  }
  for (const std::string spec :
       {"rooms:1", "rooms:7,rows=1", "rooms:12,rows=3,room_m=5,door_m=1.4,wall_m=0.3,corridor_m=4",
        "rooms:20,corridor_m=4,unique_every=1,kidnap_room=19"}) {
    SCOPED_TRACE(spec);
    const Scenario a = LoadScenario(spec);
    EXPECT_EQ(a.name, spec);
    ExpectSameScenario(a, LoadScenario(spec));
  }
}

// The look-alike property, checked with the real sensor: the room-local kidnap, start and goal
// poses see exactly the same (ID, range, bearing) list in every room, and no corridor landmark.
TEST(RoomsWorld, EveryRoomLooksTheSame) {
  for (int k : {2, 9, 64, 256}) {
    SCOPED_TRACE(k);
    RoomsLayout layout;
    const Scenario s = GenerateRoomsScenario(Rooms(k), &layout);
    const CollisionMap map(s.world);
    const LandmarkSensor sensor(s.landmarks, s.sensor, map);
    for (const Pose& local : {layout.kidnap_local, layout.start_local, layout.goal_local}) {
      const std::vector<LandmarkObservation> ref = SortedObservation(sensor, RoomToWorld(layout.room_frames[0], local));
      ASSERT_GE(ref.size(), 2u);
      for (const LandmarkObservation& o : ref) EXPECT_LE(o.id, layout.room_landmarks);
      for (int q = 1; q < k; ++q) {
        const std::vector<LandmarkObservation> z = SortedObservation(sensor, RoomToWorld(layout.room_frames[q], local));
        ASSERT_EQ(z.size(), ref.size()) << "room " << q;
        for (std::size_t i = 0; i < z.size(); ++i) {
          EXPECT_EQ(z[i].id, ref[i].id) << "room " << q;
          EXPECT_NEAR(z[i].range_m, ref[i].range_m, 1e-9) << "room " << q;
          EXPECT_NEAR(std::abs(WrapAngle(z[i].bearing_rad - ref[i].bearing_rad)), 0.0, 1e-9) << "room " << q;
        }
      }
    }
    // The kidnap pose sees at least three of its room's landmarks (Algorithm 1 needs two to pin
    // the pose down).
    std::vector<LandmarkObservation> z;
    sensor.Observe(*s.kidnap, &z);
    EXPECT_GE(z.size(), 3u);
  }
}

// Bad specs are InputErrors that name the spec and the key.
TEST(RoomsWorld, BadSpecsAreInputErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"rooms:", "rooms.K"},
      {"rooms:x", "rooms.K"},
      {"rooms:0", "rooms.K"},
      {"rooms:2000", "rooms.K"},
      {"rooms:8,colour=red", "rooms.colour"},
      {"rooms:8,rows", "rooms"},
      {"rooms:8,rows=2,rows=2", "rooms.rows"},
      {"rooms:8,rows=9", "rooms.rows"},
      {"rooms:8,room_m=abc", "rooms.room_m"},
      {"rooms:8,door_m=0.9", "rooms.door_m"},          // the robot cannot pass
      {"rooms:8,corridor_m=1.5", "rooms.corridor_m"},  // unique landmarks in sight of the doors
      {"rooms:8,kidnap_room=8", "rooms.kidnap_room"},
      {"rooms:8,unique_every=0", "rooms.unique_every"},
  };
  for (const auto& [spec, field] : cases) {
    SCOPED_TRACE(spec);
    try {
      (void)LoadScenario(spec);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(std::string(e.what()).find("rooms:"), std::string::npos) << e.what();
    }
  }
}

// Algorithm 1 from the kidnap pose: one mode per room, each at the kidnap pose's room-local place
// in its room (within 5 cm and 2 degrees), weights equal. Beyond 100 rooms equal weights fall below
// the default delta_w of 1%, so those worlds are run with the authors' 1e-4 (profiles/SCENARIOS.md).
TEST(RoomsWorld, InitialBeliefHasOneModePerRoom) {
  for (int k : {2, 5, 8, 32, 256}) {
    SCOPED_TRACE(k);
    RoomsLayout layout;
    const Scenario s = GenerateRoomsScenario(Rooms(k), &layout);
    PlannerConfig config;
    if (k > 64) config.gmm.delta_w = 1e-4;
    const std::uint64_t seed = 3;
    const RecoveryWorld world(s, config, seed);
    const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
      Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
      world.sensor().ObserveNoisy(*s.kidnap, rng, z);
    };
    const TbbExecutor ex(2);
    const InitialBeliefResult r = GenerateInitialBelief(world.map(), s.robot_radius_m, world.sensor(), world.motion(),
                                                        config.gmm, config.initial_belief, seed, sense, ex);
    ASSERT_EQ(r.belief.size(), static_cast<std::size_t>(k));
    std::vector<int> hits(k, 0);
    for (const Mode& m : r.belief.modes()) {
      EXPECT_NEAR(m.weight, 1.0 / k, 0.2 / k);
      for (int q = 0; q < k; ++q) {
        const Pose expected = RoomToWorld(layout.room_frames[q], layout.kidnap_local);
        if ((Position(m.g.mean) - Position(expected)).norm() < 0.05 &&
            std::abs(WrapAngle(m.g.mean[2] - expected[2])) < DegToRad(2.0))
          ++hits[q];
      }
    }
    for (int q = 0; q < k; ++q) EXPECT_EQ(hits[q], 1) << "room " << q;
  }
}

// NBM3P recovers from the kidnapping in rooms:8: localized to the true room, no collision.
TEST(RoomsWorld, RecoveryLocalizesInRoomsEight) {
  const Scenario s = LoadScenario("rooms:8");
  const PlannerConfig config;
  const TbbExecutor ex(2);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RecoveryRecord r = RunRecovery(s, config, seed, ex);
    EXPECT_EQ(r.initial_modes, 8) << "seed " << seed;
    EXPECT_TRUE(r.correct) << "seed " << seed << ": " << r.termination << ", error " << r.final_error_m << " m";
    EXPECT_FALSE(r.collided) << "seed " << seed;
  }
}

// The default planner scales to hundreds of modes (issue 18): at rooms:256 the blind robot's 256 modes
// are too many to plan for (exploration.max_planning_modes = 64) and no exploratory motion is within
// the risk bound (every primitive drives some rooms' modes into a wall), so NBM3P plans for the large
// belief after all, with the fast rollouts (exploration.plan_large_when_stuck), and localizes. Without
// that rule the recovery ends at step 0, unsolvable (no_admissible_motion).
TEST(RoomsWorld, TwoHundredFiftySixRoomsLocalizeWithTheDefaults) {
  const Scenario s = LoadScenario("rooms:256");
  const TbbExecutor ex(2);
  for (std::uint64_t seed : {1u, 2u}) {
    const RecoveryRecord r = RunRecovery(s, PlannerConfig{}, seed, ex);
    EXPECT_EQ(r.initial_modes, 256) << "seed " << seed;
    EXPECT_TRUE(r.correct) << "seed " << seed << ": " << r.termination;
    EXPECT_FALSE(r.collided) << "seed " << seed;
  }
  const PlannerConfig stuck = MakePlannerConfig("nbm3p", {{"exploration.plan_large_when_stuck", "false"}}, "test");
  const RecoveryRecord r = RunRecovery(s, stuck, 1, ex);
  EXPECT_EQ(r.termination, "unsolvable");
  EXPECT_EQ(r.unsolvable_reason, "no_admissible_motion");
  EXPECT_EQ(r.steps, 0);
}

}  // namespace
}  // namespace m3p
