#include "m3p/belief/gaussian.hpp"

#include <Eigen/Dense>

namespace m3p {

void EkfPredict(const UnicycleModel& model, const Control& u, Gaussian* g) {
  const Mat3 a = model.StateJacobian(g->mean, u);
  const Mat32 gj = model.NoiseJacobian(g->mean);
  g->mean = model.Propagate(g->mean, u);
  g->cov = a * g->cov * a.transpose() + gj * model.NoiseCovariance(u) * gj.transpose();
  Symmetrize(&g->cov);
}

namespace {
inline Vec2 Innovation(const Vec2& z, const Vec2& h) { return Vec2(z[0] - h[0], WrapAngle(z[1] - h[1])); }
}  // namespace

double EkfUpdateLandmark(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z, Gaussian* g) {
  const Vec2 h = LandmarkSensor::Measure(g->mean, landmark);
  const Mat23 hj = LandmarkSensor::Jacobian(g->mean, landmark);
  const Mat2 r = sensor.NoiseCovariance(h[0]);
  const Eigen::Matrix<double, 3, 2> pht = g->cov * hj.transpose();
  const Mat2 s = hj * pht + r;
  const Mat2 s_inv = s.inverse();
  const Vec2 nu = Innovation(z, h);
  const Eigen::Matrix<double, 3, 2> k = pht * s_inv;
  g->mean += k * nu;
  g->mean[2] = WrapAngle(g->mean[2]);
  const Mat3 ikh = Mat3::Identity() - k * hj;
  g->cov = ikh * g->cov * ikh.transpose() + k * r * k.transpose();
  Symmetrize(&g->cov);
  return nu.dot(s_inv * nu);
}

double EkfUpdateLandmarkObservabilityConstrained(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z,
                                                 Gaussian* g) {
  const Eigen::Vector3d n_prior = RotationAboutLandmark(g->mean, landmark);
  const double nis = EkfUpdateLandmark(sensor, landmark, z, g);
  // The update's H has n_prior in its null space, so the information along n_prior is the prior's.
  // The next prediction, linearised at the updated mean, carries the direction n_post onward:
  // re-anchor the covariance so that the information along n_post is what it was along n_prior
  // (T n_prior = n_post; (T P T^T)^-1 along n_post = P^-1 along n_prior).
  const Eigen::Vector3d n_post = RotationAboutLandmark(g->mean, landmark);
  const Mat3 t = Mat3::Identity() + (n_post - n_prior) * n_prior.transpose() / n_prior.squaredNorm();
  g->cov = t * g->cov * t.transpose();
  Symmetrize(&g->cov);
  return nis;
}

double InnovationMahalanobisSq(const LandmarkSensor& sensor, const Vec2& landmark, const Vec2& z, const Gaussian& g) {
  const Vec2 h = LandmarkSensor::Measure(g.mean, landmark);
  const Mat23 hj = LandmarkSensor::Jacobian(g.mean, landmark);
  const Mat2 s = hj * g.cov * hj.transpose() + sensor.NoiseCovariance(h[0]);
  const Vec2 nu = Innovation(z, h);
  return nu.dot(s.inverse() * nu);
}

}  // namespace m3p
