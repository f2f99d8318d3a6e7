#pragma once
// Small helpers shared by the test files.

#include "m3p/models/landmark_sensor.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p::test {

/// The built-in 6-corridor world, loaded once.
inline const Scenario& SixCorridor() {
  static const Scenario s = LoadScenario("six_corridor");
  return s;
}

/// The noise-free observation of landmark `l` (with `id`) from x.
inline LandmarkObservation Obs(int id, const Pose& x, const Vec2& l) {
  const Vec2 z = LandmarkSensor::Measure(x, l);
  return {id, z[0], z[1]};
}

/// Default sensor parameters with the given range.
inline SensorParams SensorWithRange(double range_m) {
  SensorParams sp;
  sp.range_m = range_m;
  return sp;
}

}  // namespace m3p::test
