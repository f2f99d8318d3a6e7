#pragma once
// OMPL RRT* in SE(2) for one candidate policy, deterministic and safe to run concurrently.
//
// Every call builds its own state space, SpaceInformation, ProblemDefinition, planner and sampler
// (separate OMPL planner instances are thread safe). Randomness comes only from `stream_key`: the
// state sampler is ours (SeededSE2Sampler, drawing from m3p::Rng), and the planner's own RNG (goal
// biasing) is reseeded with setLocalSeed, so no draw depends on OMPL's global seed generator or on
// construction order. Nearest-neighbour queries are exact, so the tree does not depend on the
// internal layout of OMPL's GNAT either.
//
// Termination is an iteration budget (IterationTerminationCondition), never wall-clock time: an
// optimising RRT* with a path-length objective never stops early on its own.
//
// Validity: the robot disk inflated by `clearance_m` must be free (states and, exactly, the swept
// capsule of every motion). Within `escape_radius_m` of the start, states and motions only need the
// plain robot radius, so a mode that sits close to a wall can still leave it.

#include <cstdint>
#include <string>
#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/common/types.hpp"
#include "m3p/geometry/collision_map.hpp"

namespace m3p {

struct RrtStarParams {
  int iterations = 1500;  ///< planner iterations (deterministic termination)
  double range_m = 3.0;   ///< maximum motion length (0: OMPL's default)
  double goal_bias = 0.05;
  double rewire_factor = 1.1;
  double heading_weight = 0.1;   ///< weight of the SO(2) part of the SE(2) metric
  double goal_tolerance = 0.25;  ///< SE(2) distance at which the goal counts as reached
  double clearance_m = 0.15;     ///< inflation of the robot radius for planning
  double escape_radius_m = 1.0;
  int attempts = 3;  ///< on failure, retry with twice the iterations (fresh stream)
  /// "ompl": OMPL's RRTstar; "native": m3p's own implementation of the same algorithm
  /// (rrt_star_native.cpp), several times faster, a different function of the stream key.
  std::string backend = "ompl";
};

/// The fields of RrtStarParams as parameters (sim/params.cpp mounts them as "rrt.*").
const ParamDecls<RrtStarParams>& RrtStarParamDecls();

struct PlannedPath {
  bool solved = false;          ///< an exact solution was found
  std::vector<Pose> waypoints;  ///< start ... goal
  double cost = 0.0;            ///< OMPL path-length cost
  int tree_size = 0;
  int attempts = 0;  ///< RRT* runs used (1 + retries)
};

/// Plans with up to `attempts` RRT* runs: run a uses 2^a x iterations and the stream
/// Mix64(stream_key + a), so the result stays a function of the key.
PlannedPath PlanRrtStar(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                        const RrtStarParams& params, std::uint64_t stream_key);

/// One run of the OMPL backend (no retries); `iterations` planner iterations from the stream `stream_key`.
PlannedPath PlanRrtStarOmplOnce(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                                const RrtStarParams& params, int iterations, std::uint64_t stream_key);

/// One run of the native backend (no retries); `iterations` samples from the stream `stream_key`.
PlannedPath PlanRrtStarNativeOnce(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                                  const RrtStarParams& params, int iterations, std::uint64_t stream_key);

/// The validity rule above, for post-processing: is the motion a-b acceptable for this plan?
struct PlanValidity {
  const CollisionMap* map = nullptr;
  double radius_m = 0.0;          ///< robot radius + clearance
  double relaxed_radius_m = 0.0;  ///< robot radius, near the start
  Vec2 start = Vec2::Zero();
  double escape_radius_m = 0.0;

  bool StateValid(const Vec2& p) const;
  bool MotionValid(const Vec2& a, const Vec2& b) const;
};

PlanValidity MakePlanValidity(const CollisionMap& map, double robot_radius_m, const Pose& start,
                              const RrtStarParams& params);

}  // namespace m3p
