#pragma once
// A read-only view of everything a planner or a rollout needs to know about the robot and its
// world. Cheap to copy; the referenced objects must outlive it. All members are thread safe to
// share (const queries only).

#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

struct Models {
  const CollisionMap* map = nullptr;
  const UnicycleModel* motion = nullptr;
  const LandmarkSensor* sensor = nullptr;
  double robot_radius_m = 0.0;

  bool IsFree(const Pose& x) const { return map->IsDiskFree(Position(x), robot_radius_m); }
};

}  // namespace m3p
