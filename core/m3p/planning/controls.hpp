#pragma once
// Conversion of a geometric path into an open-loop unicycle control sequence.
//
// For each segment the robot first turns in place to the segment's direction, then drives straight;
// at the end it turns to the goal heading (when asked). Turns use a constant rate of at most
// omega_max and straight runs a constant speed of at most v_max, each stretched over a whole number
// of periods dt so that, without noise, the robot ends exactly on each waypoint. The noise-free
// trajectory therefore traces the polyline itself, and a path whose motions are collision free
// gives a collision-free nominal trajectory.

#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

/// Appends the turn in place from heading `from_rad` to `to_rad` the short way round: a constant rate
/// of at most omega_max over a whole number of periods, so the noise-free robot ends on `to_rad`.
/// Nothing is appended for a turn below 1e-9 rad.
void AppendTurnInPlace(double from_rad, double to_rad, const UnicycleParams& params, std::vector<Control>* out);

std::vector<Control> ControlsFromPath(const Pose& start, const std::vector<Pose>& waypoints,
                                      const UnicycleParams& params, bool align_final_heading);

/// The noise-free trajectory of `controls` from `start` (size controls.size() + 1, start first).
std::vector<Pose> NominalTrajectory(const UnicycleModel& model, const Pose& start,
                                    const std::vector<Control>& controls);

}  // namespace m3p
