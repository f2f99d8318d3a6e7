// Planning pieces of NBM3P: the uniqueness graph and Algorithm 4 (target nodes), path-to-controls
// conversion, path shortcutting, deterministic RRT*, and Algorithm 6 (rollout information gain).

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/planning/models.hpp"
#include "m3p/planning/path_processing.hpp"
#include "m3p/planning/rollout.hpp"
#include "m3p/planning/rrt_star.hpp"
#include "m3p/planning/uniqueness_graph.hpp"

namespace {

using namespace m3p;

Polygon Rect(double x0, double y0, double x1, double y1) {
  return Polygon{"rect", {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)}};
}

SensorParams Range(double r) {
  SensorParams sp;
  sp.range_m = r;
  return sp;
}

// ---------------------------------------------------------------------------------------------
// Uniqueness graph

// SharedIds (inputs ascending, as visible() gives them): multiset intersection of IDs, not counting a
// physical landmark seen by both nodes.
TEST(UniquenessGraphTest, SharedIdsKnownAnswers) {
  const std::vector<Landmark> l{{1, Vec2(0, 0)}, {1, Vec2(1, 0)}, {1, Vec2(2, 0)},
                                {2, Vec2(3, 0)}, {3, Vec2(4, 0)}, {2, Vec2(5, 0)}};
  EXPECT_EQ(UniquenessGraph::SharedIds({0}, {0}, l), 0);              // same physical landmark
  EXPECT_EQ(UniquenessGraph::SharedIds({0}, {1}, l), 1);              // look-alikes
  EXPECT_EQ(UniquenessGraph::SharedIds({0, 1}, {2}, l), 1);           // {1,1} & {1}
  EXPECT_EQ(UniquenessGraph::SharedIds({0, 1}, {2, 3}, l), 1);        // {1,1} & {1,2}
  EXPECT_EQ(UniquenessGraph::SharedIds({0, 3, 4}, {1, 4, 5}, l), 2);  // L4 common: {1,2} & {1,2}
  EXPECT_EQ(UniquenessGraph::SharedIds({0, 1, 3}, {0, 2, 5}, l), 2);  // L0 common: {1,2} & {1,2}
  EXPECT_EQ(UniquenessGraph::SharedIds({0, 1, 2}, {0, 1, 2}, l), 0);
  EXPECT_EQ(UniquenessGraph::SharedIds({}, {0}, l), 0);
  EXPECT_EQ(UniquenessGraph::SharedIds({3}, {4}, l), 0);
  EXPECT_EQ(UniquenessGraph::SharedIds({3, 5}, {3, 5}, l), 0);
  EXPECT_EQ(UniquenessGraph::SharedIds({3}, {5}, l), 1);
}

struct GraphFixture {
  CollisionMap map{World{Bounds{0, 30, 0, 10}, {}}};
  LandmarkSensor sensor{{{1, Vec2(5, 6)},        // L0
                         {1, Vec2(15, 6)},       // L1
                         {2, Vec2(25, 6)},       // L2
                         {3, Vec2(15.5, 5)},     // L3
                         {3, Vec2(25.5, 5)},     // L4
                         {1, Vec2(7, 6)},        // L5
                         {2, Vec2(14.6, 5.3)}},  // L6
                        Range(1.5),
                        map};
  std::vector<Pose> nodes{Pose(5, 5, 0),   Pose(15, 5, 0), Pose(25, 5, 0),
                          Pose(5, 4.8, 0), Pose(10, 5, 0), Pose(7, 5, 0)};
};

// Edges and weights of a hand-made graph; visible sets per node.
TEST(UniquenessGraphTest, EdgesAndWeights) {
  const GraphFixture f;
  const UniquenessGraph g(f.nodes, f.sensor);
  EXPECT_EQ(g.visible(0), (std::vector<int>{0}));
  EXPECT_EQ(g.visible(1), (std::vector<int>{1, 3, 6}));
  EXPECT_EQ(g.visible(2), (std::vector<int>{2, 4}));
  EXPECT_EQ(g.visible(3), (std::vector<int>{0}));
  EXPECT_TRUE(g.visible(4).empty());
  EXPECT_EQ(g.visible(5), (std::vector<int>{5}));
  EXPECT_EQ(g.EdgeWeight(0, 1), 1);
  EXPECT_EQ(g.EdgeWeight(1, 0), 1);
  EXPECT_EQ(g.EdgeWeight(0, 2), 0);
  EXPECT_EQ(g.EdgeWeight(0, 3), 0);  // same physical landmark
  EXPECT_EQ(g.EdgeWeight(0, 5), 1);
  EXPECT_EQ(g.EdgeWeight(1, 2), 2);  // IDs {1,3,2} & {2,3}
  EXPECT_EQ(g.EdgeWeight(1, 3), 1);
  EXPECT_EQ(g.EdgeWeight(1, 5), 1);
  EXPECT_EQ(g.EdgeWeight(2, 3), 0);
  EXPECT_EQ(g.EdgeWeight(3, 5), 1);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(g.EdgeWeight(4, i), 0);
  EXPECT_EQ(g.num_edges(), 6u);
  for (int i = 0; i < 6; ++i)
    for (const UniquenessGraph::Edge& e : g.edges(i)) EXPECT_EQ(g.EdgeWeight(e.to, i), e.weight);
  EXPECT_EQ(g.NodesWithin(Vec2(5, 5), 0.25), (std::vector<int>{0, 3}));
}

// min_separation_m suppresses edges between nodes closer than it.
TEST(UniquenessGraphTest, MinSeparationSuppressesClosePairs) {
  const GraphFixture f;
  UniquenessGraphParams params;
  params.min_separation_m = 3.0;
  const UniquenessGraph g(f.nodes, f.sensor, params);
  EXPECT_EQ(g.EdgeWeight(0, 5), 0);  // 2 m apart
  EXPECT_EQ(g.EdgeWeight(3, 5), 0);  // 2.01 m apart
  EXPECT_EQ(g.EdgeWeight(0, 1), 1);  // 10 m apart
  EXPECT_EQ(g.EdgeWeight(1, 2), 2);
  EXPECT_EQ(g.num_edges(), 4u);
}

// Two identical rooms A (10, 5) and B (30, 5): IDs 1 and 2 in both, ID 9 only in A, optionally ID 8 only in B.
struct TargetFixture {
  explicit TargetFixture(bool with_id8) {
    std::vector<Landmark> l{{1, Vec2(10, 6)}, {2, Vec2(12, 6)}, {9, Vec2(8, 6)}, {1, Vec2(30, 6)}, {2, Vec2(32, 6)}};
    if (with_id8) l.push_back({8, Vec2(33.5, 4)});
    sensor = std::make_unique<LandmarkSensor>(l, Range(1.5), map);
    // a0..a3 then b0..b4.
    nodes = {Pose(10, 5, 0), Pose(12, 5, 0), Pose(8, 5, 0),  Pose(11, 5, 0), Pose(30, 5, 0),
             Pose(32, 5, 0), Pose(28, 5, 0), Pose(31, 5, 0), Pose(33, 5, 0)};
    graph = std::make_unique<UniquenessGraph>(nodes, *sensor);
  }
  CollisionMap map{World{Bounds{0, 40, 0, 10}, {}}};
  std::unique_ptr<LandmarkSensor> sensor;
  std::vector<Pose> nodes;
  std::unique_ptr<UniquenessGraph> graph;
};

// Algorithm 4: each mode's target is the eligible node with the least edge weight into the other modes'
// neighbourhoods. By hand: A's nodes score a0 = 2 (too close), a1 = 3, a2 = 0 (sees unique ID 9), a3 = 5;
// B's nodes score b0 = 2 (too close), b1 = 2, b2 = 0 (sees nothing: ineligible), b3 = 4, b4 = 2.
TEST(TargetSelectionTest, PicksLeastAmbiguousNode) {
  const TargetFixture f(false);
  const UniquenessGraph& g = *f.graph;
  ASSERT_EQ(g.EdgeWeight(3, 7), 2);  // a3-b3 share IDs 1 and 2
  ASSERT_EQ(g.EdgeWeight(1, 8), 1);
  ASSERT_TRUE(g.visible(6).empty());
  TargetSelectionParams params;
  params.neighbourhood_radius_m = 3.5;
  params.min_target_distance_m = 0.5;
  const std::vector<int> t = SelectTargetNodes({Pose(10, 5, 0), Pose(30, 5, 0)}, g, params);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0], 2);  // a2
  EXPECT_EQ(t[1], 5);  // b1: ties with b4 (weight 2, one landmark each), b1 is closer
  // Without the minimum distance, b0 (weight 2, distance 0) wins the tie on distance.
  params.min_target_distance_m = 0.0;
  EXPECT_EQ(SelectTargetNodes({Pose(10, 5, 0), Pose(30, 5, 0)}, g, params)[1], 4);
  // A mode whose neighbourhood has no eligible node gets -1.
  params.neighbourhood_radius_m = 1.0;
  EXPECT_EQ(SelectTargetNodes({Pose(20, 5, 0), Pose(30, 5, 0)}, g, params)[0], -1);
  EXPECT_EQ(SelectTargetNodes({Pose(28, 5, 0)}, g, params)[0], -1);  // b2 alone: sees no landmark
}

// Tie-break on the number of visible landmarks: with ID 8 next to b4, b4 (2 landmarks) beats b1 (1).
TEST(TargetSelectionTest, TieBreakPrefersMoreLandmarks) {
  const TargetFixture f(true);
  ASSERT_EQ(f.graph->visible(8).size(), 2u);
  ASSERT_EQ(f.graph->visible(5).size(), 1u);
  TargetSelectionParams params;
  params.neighbourhood_radius_m = 3.5;
  params.min_target_distance_m = 0.5;
  const std::vector<int> t = SelectTargetNodes({Pose(10, 5, 0), Pose(30, 5, 0)}, *f.graph, params);
  EXPECT_EQ(t[0], 2);
  EXPECT_EQ(t[1], 8);
}

// ---------------------------------------------------------------------------------------------
// Controls from a path

void CheckControls(const Pose& start, const std::vector<Pose>& waypoints, const UnicycleParams& p, bool align) {
  const UnicycleModel model(p);
  const std::vector<Control> u = ControlsFromPath(start, waypoints, p, align);
  for (const Control& c : u) {
    ASSERT_TRUE(model.WithinLimits(c)) << c.transpose();
    ASSERT_TRUE(c[0] == 0.0 || c[1] == 0.0);  // turn in place or drive straight
  }
  const std::vector<Pose> traj = NominalTrajectory(model, start, u);
  ASSERT_EQ(traj.size(), u.size() + 1);
  EXPECT_EQ(traj.front(), start);
  std::size_t k = 0;
  for (const Pose& w : waypoints) {
    while (k < traj.size() && (Position(traj[k]) - Position(w)).norm() > 1e-9) ++k;
    ASSERT_LT(k, traj.size()) << "waypoint (" << w.transpose() << ") not reached in order";
  }
  EXPECT_LT((Position(traj.back()) - Position(waypoints.back())).norm(), 1e-9);
  if (align) {
    EXPECT_LT(std::abs(WrapAngle(traj.back()[2] - waypoints.back()[2])), 1e-9);
  }
}

// ControlsFromPath: controls within limits; the noise-free trajectory passes through every waypoint and
// ends with the goal heading when asked.
TEST(ControlsTest, NominalTrajectoryPassesThroughWaypoints) {
  UnicycleParams p;
  const Pose start(1, 1, 0.3);
  const std::vector<Pose> path{Pose(1, 1, 0), Pose(3, 1, 0), Pose(3, 4, 0), Pose(1.5, 2.2, 0), Pose(1.5, 2.2, 2.0)};
  CheckControls(start, path, p, true);
  CheckControls(start, path, p, false);
  // Without alignment the final heading is the last segment's direction.
  const UnicycleModel model(p);
  const std::vector<Pose> traj = NominalTrajectory(model, start, ControlsFromPath(start, path, p, false));
  EXPECT_NEAR(WrapAngle(traj.back()[2] - std::atan2(2.2 - 4.0, 1.5 - 3.0)), 0.0, 1e-9);
  // Random paths with other limits and periods.
  Rng rng(StreamKey(51, StreamPurpose::kMonteCarlo));
  for (int n = 0; n < 50; ++n) {
    UnicycleParams q;
    q.dt_s = rng.Uniform(0.05, 0.3);
    q.v_max_mps = rng.Uniform(0.2, 1.0);
    q.omega_max_radps = rng.Uniform(0.3, 1.5);
    const Pose s(rng.Uniform(0, 10), rng.Uniform(0, 10), rng.Uniform(-kPi, kPi));
    std::vector<Pose> w{s};
    const int m = 2 + static_cast<int>(rng.UniformInt(5));
    for (int i = 0; i < m; ++i) w.emplace_back(rng.Uniform(0, 10), rng.Uniform(0, 10), rng.Uniform(-kPi, kPi));
    CheckControls(s, w, q, n % 2 == 0);
  }
}

// A heading-only goal (waypoint at the start) yields a pure turn.
TEST(ControlsTest, TurnInPlace) {
  UnicycleParams p;
  const std::vector<Control> u = ControlsFromPath(Pose(2, 2, 3.0), {Pose(2, 2, -3.0)}, p, true);
  ASSERT_FALSE(u.empty());
  for (const Control& c : u) EXPECT_EQ(c[0], 0.0);
  // The short way round: +0.283 rad across the seam, not -6.0.
  EXPECT_EQ(u.size(), static_cast<std::size_t>(std::ceil((2 * kPi - 6.0) / (p.omega_max_radps * p.dt_s) - 1e-9)));
  EXPECT_GT(u[0][1], 0.0);
  const std::vector<Pose> traj = NominalTrajectory(UnicycleModel(p), Pose(2, 2, 3.0), u);
  EXPECT_NEAR(WrapAngle(traj.back()[2] + 3.0), 0.0, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Path post-processing and RRT*

// A 10 x 6 world with a wall at x = 5 and a gap at y in [2.5, 3.5].
World GapWorld() { return World{Bounds{0, 10, 0, 6}, {Rect(4.8, 0, 5.2, 2.5), Rect(4.8, 3.5, 5.2, 6)}}; }

// ShortcutPostProcessor keeps the endpoints, only makes valid motions, and removes waypoints.
TEST(PathProcessingTest, ShortcutKeepsEndpointsAndValidity) {
  const CollisionMap map(GapWorld());
  const RrtStarParams rp;
  const std::vector<Pose> path{Pose(1, 1, 0), Pose(1.5, 1.5, 0), Pose(2, 2, 0), Pose(3, 3, 0), Pose(4, 3, 0),
                               Pose(5, 3, 0), Pose(6, 3, 0),     Pose(7, 3, 0), Pose(8, 2, 0), Pose(9, 1, 0)};
  const PlanValidity v = MakePlanValidity(map, 0.2, path.front(), rp);
  for (std::size_t i = 0; i + 1 < path.size(); ++i)
    ASSERT_TRUE(v.MotionValid(Position(path[i]), Position(path[i + 1])));
  ASSERT_FALSE(v.MotionValid(Vec2(1, 1), Vec2(9, 1)));  // the straight line hits the wall
  const ShortcutPostProcessor sc;
  const std::vector<Pose> out = sc.Process(path, v).waypoints;
  ASSERT_GE(out.size(), 3u);
  EXPECT_LT(out.size(), path.size());
  EXPECT_EQ(out.front(), path.front());
  EXPECT_EQ(out.back(), path.back());
  for (std::size_t i = 0; i + 1 < out.size(); ++i) EXPECT_TRUE(v.MotionValid(Position(out[i]), Position(out[i + 1])));
  EXPECT_EQ(sc.Process(path, v).waypoints, out);  // deterministic
  EXPECT_EQ(IdentityPostProcessor().Process(path, v).waypoints, path);
  EXPECT_EQ(MakePathPostProcessor("shortcut", map)->name(), "shortcut");
  EXPECT_EQ(MakePathPostProcessor("none", map)->name(), "none");
  EXPECT_EQ(MakePathPostProcessor("ceres", map)->name(), "ceres");
  EXPECT_THROW(MakePathPostProcessor("ceres-typo", map), InputError);
}

// RRT* through the gap: solved, every state and motion valid, and a pure function of the stream key.
TEST(RrtStarTest, SolvesGapWorldDeterministically) {
  const CollisionMap map(GapWorld());
  RrtStarParams rp;
  rp.iterations = 800;
  const Pose start(1, 1, 0), goal(9, 5, 0);
  const PlannedPath a = PlanRrtStar(map, 0.2, start, goal, rp, 1234);
  ASSERT_TRUE(a.solved);
  ASSERT_GE(a.waypoints.size(), 3u);  // cannot be a straight line
  EXPECT_LT((Position(a.waypoints.front()) - Position(start)).norm(), 1e-12);
  EXPECT_LT((Position(a.waypoints.back()) - Position(goal)).norm(), rp.goal_tolerance + 1e-9);
  const PlanValidity v = MakePlanValidity(map, 0.2, start, rp);
  for (std::size_t i = 0; i + 1 < a.waypoints.size(); ++i) {
    EXPECT_TRUE(v.StateValid(Position(a.waypoints[i])));
    EXPECT_TRUE(v.MotionValid(Position(a.waypoints[i]), Position(a.waypoints[i + 1]))) << i;
  }
  EXPECT_GT(a.cost, (Position(goal) - Position(start)).norm() - rp.goal_tolerance);
  const PlannedPath b = PlanRrtStar(map, 0.2, start, goal, rp, 1234);
  ASSERT_EQ(a.waypoints.size(), b.waypoints.size());
  for (std::size_t i = 0; i < a.waypoints.size(); ++i) EXPECT_EQ(a.waypoints[i], b.waypoints[i]);
  EXPECT_EQ(a.cost, b.cost);
  int different = 0;
  for (std::uint64_t key : {1235ull, 99ull, 7777ull}) {
    const PlannedPath c = PlanRrtStar(map, 0.2, start, goal, rp, key);
    EXPECT_TRUE(c.solved);
    different += c.waypoints != a.waypoints;
  }
  EXPECT_GE(different, 2);
  // A goal inside the wall cannot be solved.
  RrtStarParams quick = rp;
  quick.iterations = 50;
  quick.attempts = 1;
  EXPECT_FALSE(PlanRrtStar(map, 0.2, start, Pose(5, 1, 0), quick, 1).solved);
}

// ---------------------------------------------------------------------------------------------
// Algorithm 6

// Two identical 9.9 m rooms side by side (divider x in [9.9, 10.1]), each with ID 1 at (2, 2) and ID 2
// at (5, 2) relative to the room; ID 9 at (2, 6) in the left room's doorway region only.
struct RolloutFixture {
  CollisionMap map{World{Bounds{0, 20, 0, 8}, {Rect(9.9, 0, 10.1, 8)}}};
  UnicycleModel motion{UnicycleParams{}};
  LandmarkSensor sensor{
      {{1, Vec2(2, 2)}, {2, Vec2(5, 2)}, {9, Vec2(2, 6)}, {1, Vec2(12.1, 2)}, {2, Vec2(15.1, 2)}}, Range(1.5), map};
  Models models{&map, &motion, &sensor, 0.2};
  GmmParams gmm;
  RolloutParams params;

  static GaussianMixture TwoModes(const Pose& rel) {
    Mat3 c = Mat3::Zero();
    c.diagonal() << 0.05 * 0.05, 0.05 * 0.05, 0.03 * 0.03;
    std::vector<Mode> modes(2);
    modes[0].g = Gaussian{rel, c};
    modes[1].g = Gaussian{Pose(rel[0] + 10.1, rel[1], rel[2]), c};
    modes[0].weight = modes[1].weight = 0.5;
    modes[0].label = 0;
    modes[1].label = 1;
    return GaussianMixture(modes);
  }
};

// Driving towards the doorway disambiguates: the left-room hypothesis sees ID 9 (the right mode cannot
// explain it), the right-room hypothesis misses it (the left mode predicted it): gain n0 - nT = 1.
TEST(RolloutTest, DoorwayPolicyGainsOne) {
  const RolloutFixture f;
  const GaussianMixture b = RolloutFixture::TwoModes(Pose(2, 3.02, kPi / 2));
  const std::vector<Control> doorway(50, Control(0.5, 0.0));
  const RolloutResult left = RolloutPolicy(b, doorway, 0, f.models, f.gmm, f.params);
  EXPECT_EQ(left.modes_before, 2);
  EXPECT_EQ(left.modes_after, 1);
  EXPECT_DOUBLE_EQ(left.gain, 1.0);
  EXPECT_EQ(left.collision_step, -1);
  // ID 9 at y = 6 enters the 1.5 m range when y = 3.02 + 0.05 k >= 4.5: k = 30; the rollout stops there.
  EXPECT_EQ(left.steps, static_cast<int>(std::ceil((4.5 - 3.02) / (0.5 * 0.1))));
  const RolloutResult right = RolloutPolicy(b, doorway, 1, f.models, f.gmm, f.params);
  EXPECT_EQ(right.modes_after, 1);
  EXPECT_DOUBLE_EQ(right.gain, 1.0);
  EXPECT_EQ(right.collision_step, -1);
  EXPECT_GT(right.steps, left.steps);  // a miss is only certain once inside range - margin
  EXPECT_LE(right.steps, 50);
  // The survivor is the hypothesis' own mode: replay the rollout's most-likely belief trajectory.
  for (std::size_t hyp : {0u, 1u}) {
    GaussianMixture replay = b;
    Pose x = b[hyp].g.mean;
    std::vector<LandmarkObservation> z;
    for (std::size_t k = 0; k < doorway.size() && replay.size() > 1; ++k) {
      x = f.motion.Propagate(x, doorway[k]);
      f.sensor.Observe(x, &z);
      replay.Predict(f.motion, doorway[k]);
      replay.Update(f.sensor, z, f.gmm, f.motion.params().dt_s);
    }
    ASSERT_EQ(replay.size(), 1u);
    EXPECT_EQ(replay[0].label, static_cast<int>(hyp));
  }
  // Cut short before the doorway (max_steps), nothing is learnt.
  RolloutParams short_params = f.params;
  short_params.max_steps = 20;
  const RolloutResult cut = RolloutPolicy(b, doorway, 0, f.models, f.gmm, short_params);
  EXPECT_EQ(cut.steps, 20);
  EXPECT_EQ(cut.modes_after, 2);
  EXPECT_DOUBLE_EQ(cut.gain, 0.0);
}

// Standing still gains nothing: both rooms look the same from the same relative pose.
TEST(RolloutTest, StandingStillGainsZero) {
  const RolloutFixture f;
  const GaussianMixture b = RolloutFixture::TwoModes(Pose(2, 3.02, kPi / 2));
  const std::vector<Control> still(50, Control(0.0, 0.0));
  for (std::size_t hyp : {0u, 1u}) {
    const RolloutResult r = RolloutPolicy(b, still, hyp, f.models, f.gmm, f.params);
    EXPECT_EQ(r.modes_before, 2);
    EXPECT_EQ(r.modes_after, 2);
    EXPECT_DOUBLE_EQ(r.gain, 0.0);
    EXPECT_EQ(r.steps, 50);
    EXPECT_EQ(r.collision_step, -1);
  }
}

// Algorithm 6 as printed (CollisionModel::kPaper): driving into a wall is charged -c_fail / k at the first
// collision step k (the disk of radius 0.2 touches the divider at x = 9.7 and the right room's bound at
// x = 19.8).
TEST(RolloutTest, CollisionIsChargedAtFirstCollisionStep) {
  RolloutFixture f;
  f.params.collision_model = CollisionModel::kPaper;
  const GaussianMixture b = RolloutFixture::TwoModes(Pose(8.02, 3, 0));
  const std::vector<Control> into_wall(60, Control(0.5, 0.0));
  const int k = static_cast<int>(std::ceil((9.9 - 0.2 - 8.02) / (0.5 * f.motion.params().dt_s)));
  ASSERT_EQ(k, 34);
  for (std::size_t hyp : {0u, 1u}) {
    const RolloutResult r = RolloutPolicy(b, into_wall, hyp, f.models, f.gmm, f.params);
    EXPECT_EQ(r.collision_step, k);
    EXPECT_EQ(r.steps, k);
    EXPECT_EQ(r.modes_after, 2);
    EXPECT_TRUE(r.robot_collided);
    EXPECT_TRUE(r.risk_collision);
    EXPECT_NEAR(r.gain, -f.params.c_fail / k + 0.0, 1e-6);
  }
}

// kAvoidable: the same collision at step 34 is one the receding horizon foresees (the look-ahead runs
// from step 10 on, 10 steps ahead), so it is not charged and is no risk; the rollout stops there. A
// collision within the first unprotected_steps is charged and is the policy's risk.
TEST(RolloutTest, AvoidableCollisionsAreNotCharged) {
  RolloutFixture f;
  f.params.collision_model = CollisionModel::kAvoidable;
  const std::vector<Control> into_wall(60, Control(0.5, 0.0));
  const GaussianMixture far = RolloutFixture::TwoModes(Pose(8.02, 3, 0));
  for (std::size_t hyp : {0u, 1u}) {
    const RolloutResult r = RolloutPolicy(far, into_wall, hyp, f.models, f.gmm, f.params);
    EXPECT_EQ(r.collision_step, 34);
    EXPECT_TRUE(r.robot_collided);
    EXPECT_FALSE(r.risk_collision);
    EXPECT_DOUBLE_EQ(r.gain, 0.0);
  }
  // Starting 0.3 m from the divider: the disk touches it at step 2 (x = 9.42 + 2 x 0.05 = 9.52 ... 9.72).
  const GaussianMixture near = RolloutFixture::TwoModes(Pose(9.42, 3, 0));
  const RolloutResult r = RolloutPolicy(near, into_wall, 0, f.models, f.gmm, f.params);
  ASSERT_GT(r.collision_step, 0);
  EXPECT_LE(r.collision_step, f.params.unprotected_steps);
  EXPECT_TRUE(r.risk_collision);
  EXPECT_NEAR(r.gain, -f.params.c_fail / r.collision_step, 1e-6);
}

// kHypothesis: only the hypothesised robot's collision counts; a mode the policy drives into an obstacle
// while the hypothesised robot stays free is removed (the constraint information of Proposition 1).
TEST(RolloutTest, HypothesisModelRemovesModesDrivenIntoObstacles) {
  RolloutFixture f;
  f.params.collision_model = CollisionModel::kHypothesis;
  // Mode 0 at (7.0, 3) and mode 1 at (18.5, 3), both heading east, drive 1.5 m: mode 0 ends at 8.5, free of
  // the divider (x = 9.9); mode 1's disk (radius 0.2) reaches the room's bound (x = 20) at step 26.
  Mat3 c = Mat3::Zero();
  c.diagonal() << 0.02 * 0.02, 0.02 * 0.02, 0.01 * 0.01;
  std::vector<Mode> modes(2);
  modes[0].g = Gaussian{Pose(7.0, 3, 0), c};
  modes[1].g = Gaussian{Pose(18.5, 3, 0), c};
  modes[0].weight = modes[1].weight = 0.5;
  modes[1].label = 1;
  const GaussianMixture b(modes);
  const std::vector<Control> east(30, Control(0.5, 0.0));
  const RolloutResult r0 = RolloutPolicy(b, east, 0, f.models, f.gmm, f.params);
  EXPECT_FALSE(r0.robot_collided);
  EXPECT_EQ(r0.modes_after, 1);  // mode 1's robot disk (shrunk by its uncertainty) collides: impossible, removed
  EXPECT_DOUBLE_EQ(r0.gain, 1.0);
  const RolloutResult r1 = RolloutPolicy(b, east, 1, f.models, f.gmm, f.params);
  EXPECT_TRUE(r1.robot_collided);
  EXPECT_TRUE(r1.risk_collision);
  // Touching counts: the disk reaches x = 20 when 18.5 + 0.05 k + 0.2 >= 20, k = 26.
  EXPECT_EQ(r1.collision_step, 26);
  EXPECT_NEAR(r1.gain, -f.params.c_fail / 26, 1e-6);
}

}  // namespace
