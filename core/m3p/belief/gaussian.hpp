#pragma once
// A Gaussian belief over the robot pose and the EKF operations on it.
//
// Fixed-size Eigen throughout (no heap allocation on the hot path). The covariance update uses the
// Joseph form P = (I - K H) P (I - K H)^T + K R K^T, which keeps P symmetric positive definite under
// rounding; headings and bearing innovations are wrapped.

#include <Eigen/Core>

#include "m3p/common/types.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

struct Gaussian {
  Pose mean = Pose::Zero();
  Mat3 cov = Mat3::Identity();
};

/// EKF prediction through the unicycle model: mean = f(mean, u, 0), P = A P A^T + G Q(u) G^T.
void EkfPredict(const UnicycleModel& model, const Control& u, Gaussian* g);

/// One EKF update with the measurement z = (range, bearing) of the landmark at `landmark`.
/// Returns the normalised innovation squared nu^T S^-1 nu of this measurement (computed before the
/// update, at the current linearisation point).
double EkfUpdateLandmark(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z, Gaussian* g);

/// d(pose)/d(angle) of rotating the pose x about the landmark at l: the position turns about it, the
/// heading with it. One landmark's range and bearing do not change along it.
inline Eigen::Vector3d RotationAboutLandmark(const Pose& x, const Vec2& l) {
  return Eigen::Vector3d(-(x[1] - l.y()), x[0] - l.x(), 1.0);
}

/// EkfUpdateLandmark for a hypothesis that sees this one landmark and no other: the same update of
/// the mean and the same NIS, then the covariance re-anchored so that the information about the
/// rotation of the pose about the landmark at the updated mean equals what the prior held about it
/// at the prior mean. One landmark's range and bearing do not change under that rotation, so the
/// exact system learns nothing about it; the plain EKF's update leaves the information along the
/// prior's direction unchanged, but its correction moves the mean, and the next prediction
/// (linearised at the updated mean) carries the updated mean's direction onward, about which the
/// prior held other (in practice more) information: over a long stretch with one landmark in view a
/// mode becomes confidently wrong along the rotation (the inconsistency the observability-constrained EKF of Huang, Mourikis and
/// Roumeliotis removes, here for a known landmark, moved from the propagation Jacobian to the update).
double EkfUpdateLandmarkObservabilityConstrained(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z,
                                                 Gaussian* g);

/// Mahalanobis distance squared of z against the prediction of g, S = H P H^T + R; no update.
double InnovationMahalanobisSq(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z, const Gaussian& g);

/// Symmetrises P in place (averages it with its transpose).
inline void Symmetrize(Mat3* p) { *p = (0.5 * (*p + p->transpose())).eval(); }

/// Largest eigenvalue of the 2x2 position block of P (closed form).
inline double MaxPositionVariance(const Mat3& p) {
  const double a = p(0, 0), b = 0.5 * (p(0, 1) + p(1, 0)), c = p(1, 1);
  const double h = 0.5 * (a - c);
  return 0.5 * (a + c) + std::sqrt(h * h + b * b);
}

}  // namespace m3p
