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

/// sin(a) and cos(a) without a libm call: a reduced to r in [-pi/4, pi/4] by the nearest multiple of
/// pi/2, then Taylor polynomials in r (to r^11 and r^12). Within 1e-11 of std::sin and std::cos for
/// |a| <= 4 pi (tests/fast_likelihood_test.cpp), losing accuracy as |a| grows (the reduction is not
/// exact for large arguments). For approximations that are coarser anyway (the particles' linearised
/// pair cost); the models use std::sin and std::cos.
inline void ApproxSinCos(double a, double* sin_a, double* cos_a) {
  constexpr double kTwoOverPi = 2.0 / kPi;
  constexpr double kHalfPiHi = 1.5707963267948966;     // pi/2 rounded to a double ...
  constexpr double kHalfPiLo = 6.123233995736766e-17;  // ... and what that rounding left out
  const long long k = static_cast<long long>(a * kTwoOverPi + (a >= 0.0 ? 0.5 : -0.5));
  const double kd = static_cast<double>(k);
  const double r = (a - kd * kHalfPiHi) - kd * kHalfPiLo;
  const double r2 = r * r;
  const double s =
      r * (1.0 + r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (-1.0 / 39916800))))));
  const double c =
      1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (-1.0 / 3628800 +
                                                                                     r2 * (1.0 / 479001600))))));
  // Quadrant k mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s).
  const unsigned q = static_cast<unsigned>(k & 3);
  const double sv = (q & 1u) != 0 ? c : s;
  const double cv = (q & 1u) != 0 ? s : c;
  *sin_a = (q & 2u) != 0 ? -sv : sv;
  *cos_a = ((q + 1u) & 2u) != 0 ? -cv : cv;
}

inline double DegToRad(double d) { return d * kPi / 180.0; }
inline double RadToDeg(double r) { return r * 180.0 / kPi; }

inline Vec2 Position(const Pose& p) { return p.head<2>(); }

}  // namespace m3p
