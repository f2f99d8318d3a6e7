// The Ceres refinement of RRT* paths (CeresPathSmoother) and the tracking controls that follow a
// smooth path (TrackPath): known geometric outcomes on small worlds, the validity fallback,
// determinism (also with candidates planned in parallel), and recoveries on six_corridor.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/ceres_smoother.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/planning/path_tracking.hpp"
#include "m3p/sim/record_json.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

#include <nlohmann/json.hpp>

namespace {

using namespace m3p;

constexpr double kRobotRadius = 0.3;  // validity radius 0.45 m with the RRT* default clearance 0.15 m

Polygon Rect(double x0, double y0, double x1, double y1) {
  return Polygon{"rect", {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)}};
}

std::vector<Pose> Poses(const std::vector<Vec2>& xy, double start_heading) {
  std::vector<Pose> out;
  for (const Vec2& p : xy) out.emplace_back(p.x(), p.y(), 0.0);
  out.front()[2] = start_heading;
  return out;
}

// Largest discrete curvature (turning angle over the mean length of the two segments) and the sum of
// squared turning angles of a polyline.
struct Bending {
  double max_curvature = 0.0;
  double sum_turn_sq = 0.0;
};
Bending BendingOf(const std::vector<Pose>& path) {
  Bending b;
  for (std::size_t i = 1; i + 1 < path.size(); ++i) {
    const Vec2 a = Position(path[i]) - Position(path[i - 1]), c = Position(path[i + 1]) - Position(path[i]);
    const double turn = std::atan2(a.x() * c.y() - a.y() * c.x(), a.dot(c));
    b.max_curvature = std::max(b.max_curvature, std::abs(turn) / (0.5 * (a.norm() + c.norm())));
    b.sum_turn_sq += turn * turn;
  }
  return b;
}

void ExpectValid(const std::vector<Pose>& path, const PlanValidity& v) {
  for (std::size_t i = 0; i < path.size(); ++i) {
    EXPECT_TRUE(v.StateValid(Position(path[i]))) << i;
    if (i + 1 < path.size()) {
      EXPECT_TRUE(v.MotionValid(Position(path[i]), Position(path[i + 1]))) << i;
    }
  }
}

// Distance from p to the polyline.
double DistanceToPath(const Vec2& p, const std::vector<Pose>& path) {
  double best = (p - Position(path.front())).norm();
  for (std::size_t i = 1; i < path.size(); ++i)
    best = std::min(best, PointSegmentDistance(p, Position(path[i - 1]), Position(path[i])));
  return best;
}

// An open 20 m x 10 m floor.
const CollisionMap& OpenMap() {
  static const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  return map;
}

// The clearance field the smoother sees equals CollisionMap::Clearance at the grid points and stays
// close to it in between.
TEST(CeresSmoother, ClearanceFieldInterpolatesTheCollisionMap) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {Rect(5, 0, 15, 2)}});
  const CeresPathSmoother smoother(map, CeresSmootherParams{});
  for (const Vec2& p : {Vec2(3.0, 5.0), Vec2(10.0, 2.5), Vec2(10.0, 3.2), Vec2(4.4, 2.3)})
    EXPECT_NEAR(smoother.FieldClearance(p), map.Clearance(p), 1e-9) << p.transpose();
  Rng rng(StreamKey(3, StreamPurpose::kMonteCarlo));
  for (int i = 0; i < 200; ++i) {
    const Vec2 p(rng.Uniform(0.5, 19.5), rng.Uniform(2.2, 9.5));
    EXPECT_NEAR(smoother.FieldClearance(p), map.Clearance(p), 0.03) << p.transpose();
  }
}

// A straight path in the open stays exactly straight (every term is at its minimum there) and keeps
// its length.
TEST(CeresSmoother, StraightPathStaysStraight) {
  const CeresPathSmoother smoother(OpenMap(), CeresSmootherParams{});
  const std::vector<Pose> path = Poses({Vec2(2, 5), Vec2(7, 5), Vec2(12, 5)}, 0.0);
  const PlanValidity v = MakePlanValidity(OpenMap(), kRobotRadius, path.front(), RrtStarParams{});
  const ProcessedPath out = smoother.Process(path, v);
  ASSERT_TRUE(out.stats.attempted);
  EXPECT_FALSE(out.stats.rejected);
  EXPECT_TRUE(out.smooth);
  ASSERT_GE(out.waypoints.size(), 40u);  // densified every 0.25 m
  EXPECT_EQ(Position(out.waypoints.front()), Vec2(2, 5));
  EXPECT_EQ(Position(out.waypoints.back()), Vec2(12, 5));
  for (const Pose& p : out.waypoints) EXPECT_NEAR(p.y(), 5.0, 1e-9);
  EXPECT_NEAR(out.stats.length_after_m, 10.0, 1e-9);
  EXPECT_NEAR(out.stats.length_before_m, 10.0, 1e-12);
}

// A zig-zag (refined as it is, without the shortcut) becomes shorter and much smoother, and stays valid.
TEST(CeresSmoother, ZigZagBecomesShorterAndSmoother) {
  CeresSmootherParams params;
  params.shortcut_first = false;
  const CeresPathSmoother smoother(OpenMap(), params);
  const std::vector<Pose> path =
      Poses({Vec2(2, 5), Vec2(4, 7), Vec2(6, 3), Vec2(8, 7), Vec2(10, 3), Vec2(12, 7), Vec2(14, 5)}, 0.0);
  const PlanValidity v = MakePlanValidity(OpenMap(), kRobotRadius, path.front(), RrtStarParams{});
  const ProcessedPath out = smoother.Process(path, v);
  ASSERT_TRUE(out.smooth);
  EXPECT_FALSE(out.stats.rejected);
  EXPECT_GT(out.stats.iterations, 0);
  EXPECT_LT(out.stats.length_after_m, 0.9 * out.stats.length_before_m);
  const Bending before = BendingOf(DensifyPath(path, params.spacing_m));
  const Bending after = BendingOf(out.waypoints);
  EXPECT_LT(after.max_curvature, 0.3 * before.max_curvature);
  EXPECT_LT(after.sum_turn_sq, 0.3 * before.sum_turn_sq);
  // The curvature bound holds up to the softness of its penalty.
  EXPECT_LT(after.max_curvature, 1.5 * params.max_curvature_per_m);
  ExpectValid(out.waypoints, v);
  EXPECT_EQ(out.coarse_waypoints, path);
}

// A path squeezed against a wall (0.5 m from it, 0.05 m above the validity radius) is pushed out to
// the clearance target (validity radius + 0.4 m) although length and closeness pull it back.
TEST(CeresSmoother, SqueezedPathGainsClearance) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {Rect(5, 0, 15, 2)}});
  const CeresPathSmoother smoother(map, CeresSmootherParams{});
  const std::vector<Pose> path = Poses({Vec2(2, 2.5), Vec2(10, 2.5), Vec2(18, 2.5)}, 0.0);
  const PlanValidity v = MakePlanValidity(map, kRobotRadius, path.front(), RrtStarParams{});
  ASSERT_TRUE(v.MotionValid(Vec2(2, 2.5), Vec2(18, 2.5)));
  const ProcessedPath out = smoother.Process(path, v);
  ASSERT_TRUE(out.smooth);
  EXPECT_NEAR(out.stats.min_clearance_before_m, 0.5, 1e-9);
  EXPECT_GT(out.stats.min_clearance_after_m, 0.75);
  EXPECT_GT(out.stats.length_after_m, out.stats.length_before_m);
  ExpectValid(out.waypoints, v);
  // Over the wall's middle the path sits near the target clearance 0.85 m.
  for (const Pose& p : out.waypoints)
    if (p.x() > 8 && p.x() < 12) {
      EXPECT_NEAR(p.y(), 2.85, 0.05);
    }
}

// A refinement that would cut through a wall is rejected and the input path is kept. The smoother is
// made blind to obstacles (no clearance term, no closeness) so that the optimum of a U-turn around a
// thin wall's end cuts straight through the wall.
TEST(CeresSmoother, RefinementThroughAWallIsRejected) {
  const CollisionMap map(World{Bounds{0, 12, 0, 10}, {Rect(5.9, 0, 6.1, 7)}});
  CeresSmootherParams blind;
  blind.shortcut_first = false;
  blind.w_clearance = 0.0;
  blind.w_original = 0.0;
  const CeresPathSmoother smoother(map, blind);
  const std::vector<Pose> path = Poses({Vec2(4.5, 3), Vec2(4.5, 8.5), Vec2(7.5, 8.5), Vec2(7.5, 3)}, kPi / 2);
  const PlanValidity v = MakePlanValidity(map, kRobotRadius, path.front(), RrtStarParams{});
  ExpectValid(path, v);
  const ProcessedPath out = smoother.Process(path, v);
  EXPECT_TRUE(out.stats.attempted);
  EXPECT_TRUE(out.stats.rejected);
  EXPECT_FALSE(out.smooth);
  EXPECT_EQ(out.waypoints, path);
  EXPECT_EQ(out.coarse_waypoints, path);
  EXPECT_EQ(out.stats.length_after_m, out.stats.length_before_m);
  // With its clearance term the same smoother keeps the U-turn clear of the wall.
  CeresSmootherParams seeing = blind;
  seeing.w_clearance = CeresSmootherParams{}.w_clearance;
  seeing.w_original = CeresSmootherParams{}.w_original;
  const ProcessedPath ok = CeresPathSmoother(map, seeing).Process(path, v);
  EXPECT_FALSE(ok.stats.rejected);
  ExpectValid(ok.waypoints, v);
}

// Keeping the start heading: a first leg within keep_start_heading_max_rad of it leaves along it.
TEST(CeresSmoother, KeepsTheStartHeading) {
  const CeresPathSmoother smoother(OpenMap(), CeresSmootherParams{});
  const double heading = 0.4;  // the first leg leaves at 0 rad
  const std::vector<Pose> path = Poses({Vec2(2, 5), Vec2(6, 5), Vec2(9, 8)}, heading);
  const PlanValidity v = MakePlanValidity(OpenMap(), kRobotRadius, path.front(), RrtStarParams{});
  const ProcessedPath out = smoother.Process(path, v);
  ASSERT_TRUE(out.smooth);
  const Vec2 leg = Position(out.waypoints[1]) - Position(out.waypoints[0]);
  EXPECT_NEAR(std::atan2(leg.y(), leg.x()), heading, 1e-9);
  EXPECT_EQ(out.waypoints.front(), path.front());
}

// Same input, bit-identical output, from one smoother or another.
TEST(CeresSmoother, Deterministic) {
  CeresSmootherParams params;
  params.shortcut_first = false;
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {Rect(5, 0, 15, 2)}});
  const std::vector<Pose> path =
      Poses({Vec2(2, 5), Vec2(4, 7), Vec2(6, 3), Vec2(8, 7), Vec2(10, 2.6), Vec2(14, 5)}, 0.3);
  const PlanValidity v = MakePlanValidity(map, kRobotRadius, path.front(), RrtStarParams{});
  const ProcessedPath a = CeresPathSmoother(map, params).Process(path, v);
  const CeresPathSmoother other(map, params);
  const ProcessedPath b = other.Process(path, v);
  const ProcessedPath c = other.Process(path, v);
  ASSERT_TRUE(a.smooth);
  EXPECT_EQ(a.waypoints, b.waypoints);
  EXPECT_EQ(a.waypoints, c.waypoints);
  EXPECT_EQ(a.stats.iterations, b.stats.iterations);
  EXPECT_EQ(a.stats.length_after_m, b.stats.length_after_m);
}

TEST(CeresSmoother, RejectsInvalidParameters) {
  CeresSmootherParams p;
  p.spacing_m = 0.0;
  EXPECT_THROW(CeresPathSmoother(OpenMap(), p), InputError);
  p = {};
  p.w_clearance = -1.0;
  EXPECT_THROW(CeresPathSmoother(OpenMap(), p), InputError);
  p = {};
  p.max_curvature_per_m = std::nan("");
  EXPECT_THROW(MakePathPostProcessor("ceres", OpenMap(), p), InputError);
  EXPECT_THROW(ResolveControlsKind("smooth", nullptr), InputError);
  EXPECT_EQ(ResolveControlsKind("auto", MakePathPostProcessor("ceres", OpenMap()).get()), "track");
  EXPECT_EQ(ResolveControlsKind("auto", MakePathPostProcessor("shortcut", OpenMap()).get()), "turn_and_drive");
  EXPECT_EQ(ResolveControlsKind("track", nullptr), "track");
}

// ---------------------------------------------------------------------------------------------
// Tracking controls

struct TrackCheck {
  std::vector<Pose> trajectory;
  int stopped_steps = 0;  ///< periods with v == 0 (turns in place)
};

TrackCheck CheckTracking(const Pose& start, const std::vector<Pose>& path, const UnicycleParams& up,
                         const PathTrackingParams& tp, bool align) {
  const UnicycleModel model(up);
  const TrackedControls t = TrackPath(start, path, model, tp, align);
  EXPECT_TRUE(t.ok);
  TrackCheck c;
  for (const Control& u : t.controls) {
    EXPECT_TRUE(model.WithinLimits(u)) << u.transpose();
    EXPECT_GE(u[0], 0.0);
    c.stopped_steps += u[0] == 0.0;
  }
  c.trajectory = NominalTrajectory(model, start, t.controls);
  const Pose& end = c.trajectory.back();
  EXPECT_LE((Position(end) - Position(path.back())).norm(), tp.end_tolerance_m);
  EXPECT_NEAR((Position(end) - Position(path.back())).norm(), t.end_error_m, 1e-12);
  if (align) {
    EXPECT_LT(std::abs(WrapAngle(end[2] - path.back()[2])), 1e-9);
  }
  return c;
}

// The controls of a refined path drive the noise-free robot to the target within tolerance, keep
// moving (no stop after the start), stay within centimetres of the path, and take fewer periods than
// turn-and-drive on the shortcut path.
TEST(PathTracking, RefinedPathReachesTheTarget) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {Rect(5, 0, 15, 2), Rect(8, 6, 12, 10)}});
  const CeresPathSmoother smoother(map, CeresSmootherParams{});
  std::vector<Pose> path =
      Poses({Vec2(2, 3), Vec2(5, 4.5), Vec2(8, 3.0), Vec2(12, 3.0), Vec2(15, 4.5), Vec2(18, 6)}, 0.4);
  path.back()[2] = 1.0;  // target heading
  const PlanValidity v = MakePlanValidity(map, kRobotRadius, path.front(), RrtStarParams{});
  const ProcessedPath refined = smoother.Process(path, v);
  ASSERT_TRUE(refined.smooth);
  const UnicycleParams up;
  const PathTrackingParams tp;
  const TrackCheck c = CheckTracking(path.front(), refined.waypoints, up, tp, true);
  // The robot never stops before the end: the only periods with v = 0 are the final turn to the
  // target heading.
  std::size_t last_move = 0;
  for (std::size_t k = 1; k < c.trajectory.size(); ++k)
    if ((Position(c.trajectory[k]) - Position(c.trajectory[k - 1])).norm() > 0.0) last_move = k;
  EXPECT_EQ(static_cast<std::size_t>(c.stopped_steps), c.trajectory.size() - 1 - last_move);
  EXPECT_GT(c.stopped_steps, 0);
  for (const Pose& x : c.trajectory) EXPECT_LT(DistanceToPath(Position(x), refined.waypoints), 0.02);
  for (std::size_t k = 0; k + 1 < c.trajectory.size(); ++k) {
    EXPECT_TRUE(v.StateValid(Position(c.trajectory[k])));
    EXPECT_TRUE(v.MotionValid(Position(c.trajectory[k]), Position(c.trajectory[k + 1])));
  }
  const std::vector<Control> tad = ControlsFromPath(path.front(), refined.coarse_waypoints, up, true);
  EXPECT_LT(c.trajectory.size() - 1, tad.size());
}

// A polyline of right angles tracks as turn-and-drive (turn in place at every corner) and ends on it.
TEST(PathTracking, CornersTurnInPlace) {
  const std::vector<Pose> path = Poses({Vec2(1, 1), Vec2(4, 1), Vec2(4, 4), Vec2(1, 4)}, 0.0);
  const TrackCheck c = CheckTracking(Pose(1, 1, kPi / 2), path, UnicycleParams{}, PathTrackingParams{}, false);
  for (const Pose& x : c.trajectory) EXPECT_LT(DistanceToPath(Position(x), path), 1e-3);
  EXPECT_GT(c.stopped_steps, 0);
}

// Property: random smooth-ish paths (random gentle turns), random starts, limits and periods: the
// robot always ends within tolerance, with the target heading when asked.
TEST(PathTracking, RandomPathsEndWithinTolerance) {
  Rng rng(StreamKey(77, StreamPurpose::kMonteCarlo));
  for (int n = 0; n < 40; ++n) {
    UnicycleParams up;
    up.dt_s = rng.Uniform(0.05, 0.2);
    up.v_max_mps = rng.Uniform(0.2, 1.0);
    up.omega_max_radps = rng.Uniform(0.3, 1.5);
    std::vector<Pose> path{Pose(rng.Uniform(0, 5), rng.Uniform(0, 5), rng.Uniform(-kPi, kPi))};
    double heading = rng.Uniform(-kPi, kPi);
    const int m = 3 + static_cast<int>(rng.UniformInt(40));
    for (int i = 0; i < m; ++i) {
      heading += rng.Uniform(-0.6, 0.6);
      const double step = rng.Uniform(0.05, 1.0);
      path.emplace_back(path.back()[0] + step * std::cos(heading), path.back()[1] + step * std::sin(heading), 0.0);
    }
    path.back()[2] = rng.Uniform(-kPi, kPi);
    SCOPED_TRACE(n);
    CheckTracking(path.front(), path, up, PathTrackingParams{}, n % 2 == 0);
  }
}

// ---------------------------------------------------------------------------------------------
// On six_corridor

struct KidnapSetup {
  PlannerConfig config;
  RecoveryWorld world;
  GaussianMixture belief;
  std::unique_ptr<PathPostProcessor> post;
  explicit KidnapSetup(std::uint64_t seed) : config(CeresConfig()), world(test::SixCorridor(), config, seed) {
    const Pose truth = *test::SixCorridor().kidnap;
    const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
      Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
      world.sensor().ObserveNoisy(truth, rng, z);
    };
    belief = GenerateInitialBelief(world.map(), test::SixCorridor().robot_radius_m, world.sensor(), world.motion(),
                                   config.gmm, config.initial_belief, seed, sense)
                 .belief;
    post = MakePathPostProcessor(config.path_post_processor, world.map(), config.ceres);
  }
  static PlannerConfig CeresConfig() {
    PlannerConfig c;
    c.path_post_processor = "ceres";
    return c;
  }
  PlanningContext Context(const Executor& ex) const {
    PlanningContext ctx;
    ctx.models = world.models();
    ctx.graph = &world.graph();
    ctx.gmm = &config.gmm;
    ctx.post_processor = post.get();
    ctx.executor = &ex;
    ctx.seed = 9;
    return ctx;
  }
};

// The six candidates of the kidnap belief, refined and tracked, are bit-identical whether planned
// serially or in parallel through the TbbExecutor; each ends on its target.
TEST(CeresOnSixCorridor, CandidatesIdenticalAcrossThreads) {
  const KidnapSetup s(1);
  ASSERT_EQ(s.belief.size(), 6u);
  const Nbm3pPlanner planner(s.config.nbm3p);
  const std::vector<int> targets = planner.SelectTargets(s.belief, s.Context(Serial()));
  const std::vector<CandidatePolicy> serial = planner.GenerateCandidates(s.belief, targets, s.Context(Serial()));
  ASSERT_EQ(serial.size(), 6u);
  int refined = 0;
  for (const CandidatePolicy& c : serial) {
    refined += c.refinement.attempted && !c.refinement.rejected;
    EXPECT_EQ(c.controls_kind, c.tracking_fallback ? "turn_and_drive" : "track");
    const std::vector<Pose> traj = NominalTrajectory(s.world.motion(), c.start, c.controls);
    EXPECT_LE((Position(traj.back()) - Position(c.waypoints.back())).norm(), s.config.nbm3p.tracking.end_tolerance_m);
    for (const Control& u : c.controls) EXPECT_TRUE(s.world.motion().WithinLimits(u));
  }
  EXPECT_GE(refined, 4);
  for (int threads : {2, 4}) {
    const TbbExecutor ex(threads);
    const std::vector<CandidatePolicy> par = planner.GenerateCandidates(s.belief, targets, s.Context(ex));
    ASSERT_EQ(par.size(), serial.size());
    for (std::size_t j = 0; j < par.size(); ++j) {
      EXPECT_EQ(par[j].waypoints, serial[j].waypoints) << threads << " threads, candidate " << j;
      EXPECT_EQ(par[j].controls, serial[j].controls) << threads << " threads, candidate " << j;
      EXPECT_EQ(par[j].refinement.iterations, serial[j].refinement.iterations);
    }
  }
}

// A recovery from the paper's kidnap pose with the Ceres refinement and tracking controls still
// localizes to the true corridor, the record counts the refinements (also in its JSON), and the
// episode is the same with the serial executor and with 2 TBB threads.
TEST(CeresOnSixCorridor, RecoveryLocalizesCorrectly) {
  PlannerConfig config = KidnapSetup::CeresConfig();
  const TbbExecutor ex(2);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RecoveryRecord r = RunRecovery(test::SixCorridor(), config, seed, ex);
    if (seed == 1) {
      const RecoveryRecord serial = RunRecovery(test::SixCorridor(), config, seed, Serial());
      EXPECT_EQ(serial.mode_history, r.mode_history);
      EXPECT_EQ(serial.final_true_pose, r.final_true_pose);
      EXPECT_EQ(serial.distance_m, r.distance_m);
      ASSERT_EQ(serial.replans.size(), r.replans.size());
      for (std::size_t i = 0; i < r.replans.size(); ++i) {
        EXPECT_EQ(serial.replans[i].scores, r.replans[i].scores);
        ASSERT_EQ(serial.replans[i].candidate_paths.size(), r.replans[i].candidate_paths.size());
        for (std::size_t c = 0; c < r.replans[i].candidate_paths.size(); ++c)
          EXPECT_EQ(serial.replans[i].candidate_paths[c].length_after_m,
                    r.replans[i].candidate_paths[c].length_after_m);
      }
      const nlohmann::json j = nlohmann::json::parse(RecoveryRecordToJson(r));
      for (const char* key : {"distance_m", "refinements", "refinements_rejected", "tracking_fallbacks", "refine_s"})
        EXPECT_TRUE(j.contains(key)) << key;
      EXPECT_EQ(j["refinements"].get<int>(), r.refinements);
      const nlohmann::json& first = j["replans"][0];
      EXPECT_EQ(first["candidate_paths"].size(), static_cast<std::size_t>(r.replans[0].candidates));
      for (const char* key : {"controls", "refined", "rejected", "length_before_m", "length_after_m",
                              "min_clearance_before_m", "min_clearance_after_m", "solve_s", "iterations", "points"})
        EXPECT_TRUE(first["candidate_paths"][0].contains(key)) << key;
    }
    EXPECT_TRUE(r.correct) << "seed " << seed << ": " << r.termination;
    EXPECT_FALSE(r.collided) << "seed " << seed;
    EXPECT_GT(r.refinements, 0);
    EXPECT_LE(r.refinements_rejected, r.refinements);
    EXPECT_GT(r.distance_m, 0.0);
    int tracked = 0;
    for (const ReplanRecord& p : r.replans) {
      ASSERT_EQ(p.candidate_paths.size(), static_cast<std::size_t>(p.candidates));
      for (const std::string& k : p.candidate_controls) tracked += k == "track";
    }
    EXPECT_GT(tracked, 0);
  }
}

}  // namespace
