#pragma once
// Basic value types shared by every part of m3p.
//
// Frames and units: the world frame is planar, x and y in metres, heading theta in radians measured
// counter-clockwise from +x and kept wrapped to [-pi, pi). Controls are (v [m/s], omega [rad/s]).

#include <Eigen/Core>
#include <cmath>
#include <numbers>

namespace m3p {

using Pose = Eigen::Vector3d;     ///< (x [m], y [m], theta [rad])
using Control = Eigen::Vector2d;  ///< (v [m/s], omega [rad/s])
using Vec2 = Eigen::Vector2d;
using Mat3 = Eigen::Matrix3d;
using Mat2 = Eigen::Matrix2d;

inline constexpr double kPi = std::numbers::pi;

/// Wraps an angle to [-pi, pi).
inline double WrapAngle(double a) {
  if (a >= -kPi && a < kPi) return a;
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

inline double DegToRad(double d) { return d * kPi / 180.0; }
inline double RadToDeg(double r) { return r * 180.0 / kPi; }

inline Vec2 Position(const Pose& p) { return p.head<2>(); }

}  // namespace m3p
