// PlanRrtStar (rrt_star.hpp): the attempts and the backend choice over one run of either backend
// (rrt_star_ompl.cpp, rrt_star_native.cpp).
#include "m3p/planning/rrt_star.hpp"

#include <algorithm>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

PlannedPath PlanRrtStar(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                        const RrtStarParams& params, std::uint64_t stream_key) {
  const bool native = params.backend == "native";
  if (!native && params.backend != "ompl")
    throw InputError("planner configuration", "rrt.backend", "expected ompl or native, got '" + params.backend + "'");
  PlannedPath out;
  for (int a = 0; a < std::max(1, params.attempts); ++a) {
    const int iterations = params.iterations << a;
    const std::uint64_t key = Mix64(stream_key + a);
    out = native ? PlanRrtStarNativeOnce(map, robot_radius_m, start, goal, params, iterations, key)
                 : PlanRrtStarOmplOnce(map, robot_radius_m, start, goal, params, iterations, key);
    out.attempts = a + 1;
    if (out.solved) break;
  }
  return out;
}

const ParamDecls<RrtStarParams>& RrtStarParamDecls() {
  static const ParamDecls<RrtStarParams> decls = [] {
    ParamDecls<RrtStarParams> d;
    // --- RRT* ---
    d.Int("iterations", "", 1, 10000000, "RRT* iteration budget (deterministic termination)",
          &RrtStarParams::iterations);
    d.Real("range_m", "m", 0, 1e6, "maximum motion length (0: OMPL's default)", &RrtStarParams::range_m);
    d.Real("goal_bias", "", 0, 1, "goal bias", &RrtStarParams::goal_bias);
    d.Real("rewire_factor", "", 0, 100, "RRT* rewire factor", &RrtStarParams::rewire_factor).Probe("0");
    d.Real("heading_weight", "", 0, 100, "weight of the SO(2) part of the SE(2) metric",
           &RrtStarParams::heading_weight);
    d.Real("goal_tolerance", "", 0, 100, "SE(2) distance at which the goal counts as reached",
           &RrtStarParams::goal_tolerance);
    d.Real("clearance_m", "m", 0, 10, "inflation of the robot radius for planning", &RrtStarParams::clearance_m);
    d.Real("escape_radius_m", "m", 0, 100, "near the start only the bare radius must be free",
           &RrtStarParams::escape_radius_m);
    d.Int("attempts", "", 1, 20, "RRT* runs on failure (each with twice the iterations)", &RrtStarParams::attempts);
    d.Choice("backend", {"ompl", "native"},
             "RRT* implementation: OMPL's RRTstar, or m3p's own (the same algorithm, several times faster)",
             &RrtStarParams::backend);
    return d;
  }();
  return decls;
}

}  // namespace m3p
