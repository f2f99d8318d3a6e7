#pragma once
// What the world generators (rooms.cpp: `rooms:K`, office.cpp: `office:SEED`) share: the spec's
// comma-separated parts, axis-aligned wall rectangles, and six_corridor's robot, motion and sensor
// models (the paper's), so that only the world differs between them.

#include <string>
#include <vector>

#include "m3p/scenario/scenario.hpp"

namespace m3p::generated {

/// six_corridor's robot radius [m].
inline constexpr double kRobotRadiusM = 0.46;
/// The narrowest door or corridor RRT* can pass: the robot disk plus RrtStarParams::clearance_m (0.15 m)
/// on both sides, and a little margin.
inline constexpr double kMinDoorM = 2.0 * (kRobotRadiusM + 0.15) + 0.08;

/// The parts of `rest` between commas ("8,rows=2" -> {"8", "rows=2"}; "" -> {""}).
std::vector<std::string> SplitSpec(const std::string& rest);

/// The axis-aligned rectangle [x0, x1] x [y0, y1] as a named obstacle polygon.
Polygon Rect(std::string name, double x0, double y0, double x1, double y1);

/// Gives `s` six_corridor's robot (radius, the given bumper), unicycle motion model and landmark
/// sensor (its noise, full field of view) with the given range.
void UseSixCorridorModels(Scenario* s, bool bumper, double range_m);

}  // namespace m3p::generated
