// The RRT* validity rule (PlanValidity, rrt_star.hpp), shared by both backends and post-processing.
#include "m3p/planning/rrt_star.hpp"

namespace m3p {

bool PlanValidity::StateValid(const Vec2& p) const {
  if (map->IsDiskFree(p, radius_m)) return true;
  return (p - start).norm() <= escape_radius_m && map->IsDiskFree(p, relaxed_radius_m);
}

bool PlanValidity::MotionValid(const Vec2& a, const Vec2& b) const {
  if (map->IsCapsuleFree(a, b, radius_m)) return true;
  return (a - start).norm() <= escape_radius_m && (b - start).norm() <= escape_radius_m &&
         map->IsCapsuleFree(a, b, relaxed_radius_m);
}

PlanValidity MakePlanValidity(const CollisionMap& map, double robot_radius_m, const Pose& start,
                              const RrtStarParams& params) {
  PlanValidity v;
  v.map = &map;
  v.radius_m = robot_radius_m + params.clearance_m;
  v.relaxed_radius_m = robot_radius_m;
  v.start = Position(start);
  v.escape_radius_m = params.escape_radius_m;
  return v;
}

}  // namespace m3p
