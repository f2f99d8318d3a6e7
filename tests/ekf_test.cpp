// EKF of one Gaussian: prediction through eq. 10, the landmark update (against the information
// form), numerical robustness, and UpdateWithObservations' association, counts and D^2 (eq. 3).

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::Obs;
using test::SensorWithRange;

Mat3 RandomSpd(Rng& rng, double scale) {
  Mat3 l;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) l(i, j) = scale * rng.Normal();
  return l * l.transpose() + 0.05 * scale * scale * Mat3::Identity();
}

SensorParams NoisySensor(double range) {
  SensorParams sp;
  sp.range_m = range;
  sp.sigma_range_m = 0.05;
  sp.sigma_bearing_rad = 0.02;
  sp.eta_range = 0.02;
  sp.eta_bearing = 0.005;
  return sp;
}

// EkfPredict: mean = f(mean, u, 0) and P = A P A^T + G Q G^T, with A, G and Q written out by hand.
TEST(EkfTest, PredictKnownAnswer) {
  UnicycleParams up;
  up.dt_s = 0.2;
  up.sigma_v_mps = 0.01;
  up.eta_v = 0.1;
  up.sigma_omega_radps = 0.02;
  up.eta_omega = 0.05;
  const UnicycleModel model(up);
  Gaussian g;
  g.mean = Pose(1.0, 2.0, 0.7);
  g.cov << 0.04, 0.01, 0.002, 0.01, 0.09, -0.003, 0.002, -0.003, 0.01;
  const Mat3 p0 = g.cov;
  const Control u(0.4, -0.3);
  EkfPredict(model, u, &g);
  const double c = std::cos(0.7), s = std::sin(0.7), dt = 0.2;
  EXPECT_NEAR(g.mean[0], 1.0 + 0.4 * dt * c, 1e-15);
  EXPECT_NEAR(g.mean[1], 2.0 + 0.4 * dt * s, 1e-15);
  EXPECT_NEAR(g.mean[2], 0.7 - 0.3 * dt, 1e-15);
  Mat3 a;
  a << 1, 0, -0.4 * dt * s, 0, 1, 0.4 * dt * c, 0, 0, 1;
  Eigen::Matrix<double, 3, 2> gj;
  gj << dt * c, 0, dt * s, 0, 0, dt;
  Mat2 q = Mat2::Zero();
  q(0, 0) = std::pow(0.1 * 0.4 + 0.01, 2);
  q(1, 1) = std::pow(0.05 * 0.3 + 0.02, 2);
  const Mat3 expected = a * p0 * a.transpose() + gj * q * gj.transpose();
  EXPECT_LT((g.cov - expected).cwiseAbs().maxCoeff(), 1e-15);
  // With u = 0 the mean stays and only G Q G^T (with the speed-independent sigmas) is added.
  Gaussian h;
  h.mean = Pose(1.0, 2.0, 0.7);
  h.cov = p0;
  EkfPredict(model, Control(0, 0), &h);
  EXPECT_EQ(h.mean, Pose(1.0, 2.0, 0.7));
  Mat2 q0 = Mat2::Zero();
  q0(0, 0) = 0.01 * 0.01;
  q0(1, 1) = 0.02 * 0.02;
  EXPECT_LT((h.cov - (p0 + gj * q0 * gj.transpose())).cwiseAbs().maxCoeff(), 1e-15);
}

// Symmetrize replaces P by (P + P^T) / 2, which is exactly symmetric.
TEST(EkfTest, SymmetrizeAveragesWithTranspose) {
  Mat3 p;
  p << 1, 1, 5, 3, 1, 7, 9, 11, 1;
  Mat3 expected;
  expected << 1, 2, 7, 2, 1, 9, 7, 9, 1;
  Symmetrize(&p);
  EXPECT_EQ(p, expected);
  EXPECT_EQ(p, p.transpose());
}

// A random hypothesis g (cov scale drawn from [cov_lo, cov_hi]), a landmark l at a distance drawn
// from [dist_lo, dist_hi] of its mean, and a measurement z of l with Gaussian noise added to the
// prediction (range_noise, bearing_noise).
struct LandmarkCase {
  Gaussian g;
  Vec2 l;
  Vec2 z;
};
LandmarkCase RandomLandmarkCase(Rng& rng, double cov_lo, double cov_hi, double dist_lo, double dist_hi,
                                double range_noise, double bearing_noise) {
  LandmarkCase c;
  c.g.mean = Pose(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-kPi, kPi));
  c.g.cov = RandomSpd(rng, rng.Uniform(cov_lo, cov_hi));
  const double ang = rng.Uniform(-kPi, kPi), dist = rng.Uniform(dist_lo, dist_hi);
  c.l = Position(c.g.mean) + dist * Vec2(std::cos(ang), std::sin(ang));
  const Vec2 h = LandmarkSensor::Measure(c.g.mean, c.l);
  c.z = Vec2(h[0] + range_noise * rng.Normal(), WrapAngle(h[1] + bearing_noise * rng.Normal()));
  return c;
}

// EkfUpdateLandmark equals the information-form update of the linearised model; it returns nu^T S^-1 nu.
TEST(EkfTest, UpdateMatchesInformationForm) {
  const CollisionMap map(World{Bounds{-10, 10, -10, 10}, {}});
  const LandmarkSensor sensor({}, NoisySensor(3.0), map);
  Rng rng(StreamKey(31, StreamPurpose::kMonteCarlo));
  for (int n = 0; n < 500; ++n) {
    auto [g, l, z] = RandomLandmarkCase(rng, 0.02, 0.4, 0.5, 3.0, 0.2, 0.3);
    const Vec2 h = LandmarkSensor::Measure(g.mean, l);
    // Reference: information form with H and R at the prior mean.
    const Mat23 hj = LandmarkSensor::Jacobian(g.mean, l);
    const Mat2 r = sensor.NoiseCovariance(h[0]);
    const Vec2 nu(z[0] - h[0], WrapAngle(z[1] - h[1]));
    const Mat3 p_post = (g.cov.inverse() + hj.transpose() * r.inverse() * hj).inverse();
    Pose m_post = g.mean + p_post * hj.transpose() * r.inverse() * nu;
    m_post[2] = WrapAngle(m_post[2]);
    const Mat2 s = hj * g.cov * hj.transpose() + r;
    const double nis = nu.dot(s.inverse() * nu);
    const double maha = InnovationMahalanobisSq(sensor, l, z, g);

    const double got = EkfUpdateLandmark(sensor, l, z, &g);
    EXPECT_NEAR(got, nis, 1e-9 * std::max(1.0, nis)) << "n=" << n;
    EXPECT_NEAR(maha, nis, 1e-9 * std::max(1.0, nis)) << "n=" << n;
    EXPECT_LT((g.cov - p_post).cwiseAbs().maxCoeff(), 1e-9) << "n=" << n;
    Pose dm = g.mean - m_post;
    dm[2] = WrapAngle(dm[2]);
    EXPECT_LT(dm.cwiseAbs().maxCoeff(), 1e-9) << "n=" << n;
  }
}

// A landmark far ahead on the x axis makes the range linear in x: var(x) -> 1/(1/p + 1/r).
TEST(EkfTest, UpdateScalarClosedForm) {
  const CollisionMap map(World{Bounds{-10, 10, -10, 10}, {}});
  SensorParams sp;
  sp.range_m = 3.0;
  sp.sigma_range_m = 0.1;
  sp.sigma_bearing_rad = 0.01;
  const LandmarkSensor sensor({}, sp, map);
  Gaussian g;
  g.mean = Pose(0.0, 0.0, 0.0);
  const double p = 0.04, r = 0.01;
  g.cov = Mat3::Zero();
  g.cov(0, 0) = p;
  g.cov(1, 1) = 1e-4;
  g.cov(2, 2) = 1e-4;
  const Vec2 l(1000.0, 0.0);
  const double z_range = 1000.0 - 0.15;  // the landmark looks 0.15 m closer: x moved forward
  EkfUpdateLandmark(sensor, l, Vec2(z_range, 0.0), &g);
  EXPECT_NEAR(g.cov(0, 0), 1.0 / (1.0 / p + 1.0 / r), 1e-12);
  EXPECT_NEAR(g.mean[0], 0.15 * p / (p + r), 1e-12);
  EXPECT_NEAR(g.mean[1], 0.0, 1e-12);
  EXPECT_NEAR(g.cov(0, 1), 0.0, 1e-12);
}

// The information a covariance holds about rotating the pose about landmark l, at the pose x:
// N^T P^-1 N with N = d(pose)/d(angle) of that rotation.
double RotationInformation(const Mat3& p, const Pose& x, const Vec2& l) {
  const Eigen::Vector3d n = RotationAboutLandmark(x, l);
  return n.dot(p.ldlt().solve(n));
}

// One landmark's range and bearing do not change when the pose rotates about it. The constrained
// update moves the mean as the plain one does and returns its NIS, and keeps exactly the prior's
// information about that rotation: at the updated mean as much as the prior held at the prior mean
// (the plain update keeps it along the prior's direction only, and with its mean moved the direction
// the next prediction carries is another: its information there differs, the inconsistency). P stays
// symmetric positive definite, and a zero innovation is the plain update.
TEST(EkfTest, ObservabilityConstrainedUpdateLearnsNothingAboutTheRotationAboutTheLandmark) {
  const CollisionMap map(World{Bounds{-10, 10, -10, 10}, {}});
  const LandmarkSensor sensor({}, NoisySensor(3.0), map);
  Rng rng(StreamKey(37, StreamPurpose::kMonteCarlo));
  const int cases = 300;
  int plain_changes = 0;  // cases where the plain EKF's information there moved by more than 1%
  for (int n = 0; n < cases; ++n) {
    const auto [g, l, z] = RandomLandmarkCase(rng, 0.05, 0.3, 0.5, 2.5, 0.1, 0.05);
    Gaussian plain = g, constrained = g;
    const double nis_plain = EkfUpdateLandmark(sensor, l, z, &plain);
    const double nis = EkfUpdateLandmarkObservabilityConstrained(sensor, l, z, &constrained);
    EXPECT_NEAR(nis, nis_plain, 1e-9 * std::max(1.0, nis_plain)) << "n=" << n;
    EXPECT_LT((constrained.mean - plain.mean).cwiseAbs().maxCoeff(), 1e-12) << "n=" << n;
    EXPECT_LT((constrained.cov - constrained.cov.transpose()).cwiseAbs().maxCoeff(), 1e-12) << "n=" << n;
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat3>(constrained.cov).eigenvalues().minCoeff(), 0.0) << "n=" << n;
    const double prior = RotationInformation(g.cov, g.mean, l);
    EXPECT_NEAR(RotationInformation(constrained.cov, constrained.mean, l), prior, 1e-8 * prior) << "n=" << n;
    // The plain update: unchanged along the prior's direction (H's null space) ...
    EXPECT_NEAR(RotationInformation(plain.cov, g.mean, l), prior, 1e-8 * prior) << "n=" << n;
    // ... but not along the updated mean's.
    plain_changes += std::abs(RotationInformation(plain.cov, plain.mean, l) - prior) > 0.01 * prior;
  }
  EXPECT_GT(plain_changes, cases / 3);

  // Zero innovation: the mean does not move, the same update.
  Gaussian g;
  g.mean = Pose(0.3, -0.2, 0.4);
  g.cov = RandomSpd(rng, 0.2);
  const Vec2 l(1.5, 0.7);
  const Vec2 z = LandmarkSensor::Measure(g.mean, l);
  Gaussian plain = g, constrained = g;
  EkfUpdateLandmark(sensor, l, z, &plain);
  EkfUpdateLandmarkObservabilityConstrained(sensor, l, z, &constrained);
  EXPECT_LT((plain.cov - constrained.cov).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((plain.mean - constrained.mean).cwiseAbs().maxCoeff(), 1e-12);
}

// After many random predictions and updates (some with huge innovations) P stays symmetric positive
// definite and the heading wrapped.
TEST(EkfTest, CovarianceStaysSymmetricPositiveDefinite) {
  const CollisionMap map(World{Bounds{-100, 100, -100, 100}, {}});
  const LandmarkSensor sensor({}, NoisySensor(3.0), map);
  const UnicycleModel model(UnicycleParams{});
  Rng rng(StreamKey(32, StreamPurpose::kMonteCarlo));
  Gaussian g;
  g.mean = Pose(0, 0, 0);
  g.cov = Mat3::Identity() * 0.01;
  int updates = 0;
  for (int step = 0; step < 2000; ++step) {
    EkfPredict(model, Control(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.6, 0.6)), &g);
    const int k = static_cast<int>(rng.UniformInt(4));
    for (int j = 0; j < k; ++j) {
      const double ang = rng.Uniform(-kPi, kPi), dist = rng.Uniform(0.3, 3.0);
      const Vec2 l = Position(g.mean) + dist * Vec2(std::cos(ang), std::sin(ang));
      Vec2 z = LandmarkSensor::Measure(g.mean, l);
      if (rng.Uniform01() < 0.1) {
        z = Vec2(z[0] + rng.Uniform(-5, 5), rng.Uniform(-kPi, kPi));  // huge innovation
      } else {
        z += Vec2(0.05 * rng.Normal(), 0.02 * rng.Normal());
        z[1] = WrapAngle(z[1]);
      }
      const double nis = EkfUpdateLandmark(sensor, l, z, &g);
      ASSERT_TRUE(std::isfinite(nis));
      ASSERT_GE(nis, 0.0);
      ++updates;
    }
    ASSERT_TRUE(g.mean.allFinite());
    ASSERT_GE(g.mean[2], -kPi);
    ASSERT_LT(g.mean[2], kPi);
    ASSERT_LE((g.cov - g.cov.transpose()).cwiseAbs().maxCoeff(), 1e-12 * g.cov.cwiseAbs().maxCoeff()) << step;
    Eigen::LLT<Mat3> llt(g.cov);
    ASSERT_EQ(llt.info(), Eigen::Success) << step;
    Eigen::SelfAdjointEigenSolver<Mat3> eig(g.cov);
    ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0) << step;
  }
  EXPECT_GT(updates, 2000);
}

// World for association: robot at (5, 5, 0); two look-alike landmarks (ID 7) east and north, a
// unique ID 3 to the west, and ID 9 just inside the range limit to the south.
struct AssocFixture {
  CollisionMap map{World{Bounds{0, 10, 0, 10}, {}}};
  LandmarkSensor sensor{{{7, Vec2(7, 5)}, {7, Vec2(5, 7)}, {3, Vec2(3, 5)}, {9, Vec2(5, 2.02)}}, NoisySensor(3.0), map};
  Pose truth{5, 5, 0};
  Gaussian Prior() const {
    Gaussian g;
    g.mean = truth;
    g.cov = Mat3::Identity() * 1e-4;  // margins: 0.05 m, 0.03 rad
    return g;
  }
  LandmarkObservation Of(int i) const { return Obs(sensor.landmarks()[i].id, truth, sensor.landmarks()[i].position); }
};

// Same-ID observations pair with the landmark nearer in Mahalanobis distance, whatever their order.
TEST(MeasurementUpdateTest, AssociatesLookAlikesByMahalanobis) {
  const AssocFixture f;
  const Gaussian g = f.Prior();
  std::vector<PredictedLandmark> pv;
  f.sensor.PredictVisible(g.mean, 0.05, 0.03, &pv);
  ASSERT_EQ(pv.size(), 4u);
  std::vector<Association> assoc;
  // Observation 0 is of landmark 1 (north), observation 1 of landmark 0 (east).
  AssociateById(f.sensor, {f.Of(1), f.Of(0)}, pv, g, 18.42, &assoc);
  ASSERT_EQ(assoc.size(), 2u);
  EXPECT_EQ(assoc[0].obs, 0);
  EXPECT_EQ(assoc[0].landmark, 1);
  EXPECT_EQ(assoc[1].obs, 1);
  EXPECT_EQ(assoc[1].landmark, 0);
  // A single slightly perturbed ID-7 observation near the north landmark pairs with it.
  LandmarkObservation o = f.Of(1);
  o.range_m += 0.03;
  o.bearing_rad += 0.02;
  AssociateById(f.sensor, {o}, pv, g, 18.42, &assoc);
  ASSERT_EQ(assoc.size(), 1u);
  EXPECT_EQ(assoc[0].landmark, 1);
  // An observation with an ID nobody predicts is not associated.
  AssociateById(f.sensor, {LandmarkObservation{42, 2.0, 0.0}}, pv, g, 18.42, &assoc);
  EXPECT_TRUE(assoc.empty());
}

// Full agreement: every observation matched, counts equal, D^2 = matched NIS (~0 without noise).
TEST(MeasurementUpdateTest, CountsWhenEverythingMatches) {
  const AssocFixture f;
  MeasurementUpdateParams params;
  params.unmatched_mahalanobis_sq = 7.5;
  Gaussian g = f.Prior();
  const MeasurementFit fit = UpdateWithObservations(f.sensor, {f.Of(1), f.Of(2), f.Of(0)}, params, &g);
  EXPECT_EQ(fit.n_observed, 3);
  EXPECT_EQ(fit.n_predicted, 3);  // three certain; landmark 3 is only 'maybe' and not observed
  EXPECT_EQ(fit.n_matched, 3);
  EXPECT_EQ(fit.n_unexpected, 0);
  EXPECT_EQ(fit.n_missed, 0);
  EXPECT_NEAR(fit.matched_nis, 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(fit.mahalanobis_sq, fit.matched_nis);
  EXPECT_LT((Position(g.mean) - Position(f.truth)).norm(), 1e-9);
  EXPECT_LT(g.cov(0, 0), 1e-4);  // information was gained
  // The 'maybe' landmark near the range limit counts as predicted once it is observed.
  g = f.Prior();
  const MeasurementFit fit4 = UpdateWithObservations(f.sensor, {f.Of(0), f.Of(1), f.Of(2), f.Of(3)}, params, &g);
  EXPECT_EQ(fit4.n_observed, 4);
  EXPECT_EQ(fit4.n_predicted, 4);
  EXPECT_EQ(fit4.n_matched, 4);
  EXPECT_EQ(fit4.n_missed, 0);
}

// Gate: a far-off observation of a predicted ID is not associated (unexpected); certain landmarks not
// observed are missed; D^2 = matched NIS + unmatched * (unexpected + missed).
TEST(MeasurementUpdateTest, GateAndMismatchCounts) {
  const AssocFixture f;
  MeasurementUpdateParams params;
  params.unmatched_mahalanobis_sq = 7.5;
  Gaussian g = f.Prior();
  LandmarkObservation noisy0 = f.Of(0);
  noisy0.range_m += 0.04;
  const LandmarkObservation far7{7, 2.0, kPi - 0.01};  // an ID 7 to the west: no ID-7 landmark there
  const MeasurementFit fit = UpdateWithObservations(f.sensor, {noisy0, far7}, params, &g);
  EXPECT_EQ(fit.n_observed, 2);
  EXPECT_EQ(fit.n_predicted, 3);
  EXPECT_EQ(fit.n_matched, 1);
  EXPECT_EQ(fit.n_unexpected, 1);
  EXPECT_EQ(fit.n_missed, 2);  // landmarks 1 and 2
  EXPECT_GT(fit.matched_nis, 0.1);
  EXPECT_NEAR(fit.mahalanobis_sq, fit.matched_nis + 7.5 * 3, 1e-12);
  // The matched NIS is the innovation of the one matched pair at the prior.
  const Gaussian prior = f.Prior();
  EXPECT_NEAR(fit.matched_nis,
              InnovationMahalanobisSq(f.sensor, Vec2(7, 5), Vec2(noisy0.range_m, noisy0.bearing_rad), prior), 1e-9);
  // Nothing observed: every certain landmark missed, the 'maybe' one not.
  g = f.Prior();
  const MeasurementFit none = UpdateWithObservations(f.sensor, {}, params, &g);
  EXPECT_EQ(none.n_observed, 0);
  EXPECT_EQ(none.n_predicted, 3);
  EXPECT_EQ(none.n_matched, 0);
  EXPECT_EQ(none.n_missed, 3);
  EXPECT_DOUBLE_EQ(none.mahalanobis_sq, 7.5 * 3);
  EXPECT_EQ(g.mean, prior.mean);
  EXPECT_EQ(g.cov, prior.cov);
}

// update_state = false reports the same fit and leaves the Gaussian untouched.
TEST(MeasurementUpdateTest, FitWithoutUpdate) {
  const AssocFixture f;
  MeasurementUpdateParams params;
  Gaussian g = f.Prior();
  LandmarkObservation o = f.Of(2);
  o.bearing_rad += 0.03;
  const MeasurementFit fit = UpdateWithObservations(f.sensor, {o, f.Of(0)}, params, &g, false);
  EXPECT_EQ(g.mean, f.Prior().mean);
  EXPECT_EQ(g.cov, f.Prior().cov);
  EXPECT_EQ(fit.n_matched, 2);
  EXPECT_EQ(fit.n_missed, 1);
  EXPECT_NEAR(fit.mahalanobis_sq, fit.matched_nis + params.unmatched_mahalanobis_sq, 1e-12);
  EXPECT_GT(fit.matched_nis, 0.1);
}

// Two distant landmarks (nearly linear model) whose bearings share the same heading error; the prior is
// broad in heading, so the two innovations are strongly correlated.
struct JointFixture {
  CollisionMap map{World{Bounds{-100, 100, -100, 100}, {}}};
  LandmarkSensor sensor{{{1, Vec2(55, 5)}, {2, Vec2(5, 55)}}, SensorWithRange(100.0), map};
  std::vector<LandmarkObservation> z{{1, 50.0, -0.05}, {2, 50.0, kPi / 2 - 0.05}};
  Gaussian Prior() const {
    Gaussian g;
    g.mean = Pose(5, 5, 0);
    g.cov = Mat3::Zero();
    g.cov.diagonal() << 0.04, 0.04, 0.01;
    return g;
  }
  // nu^T S^-1 nu of the stacked measurement, S = H P H^T + R.
  double JointNis() const {
    const Gaussian g = Prior();
    Eigen::Matrix<double, 4, 3> h;
    Eigen::Vector4d nu;
    Eigen::Matrix4d r = Eigen::Matrix4d::Zero();
    for (int j = 0; j < 2; ++j) {
      const Vec2 l = sensor.landmarks()[j].position;
      const Vec2 hx = LandmarkSensor::Measure(g.mean, l);
      h.block<2, 3>(2 * j, 0) = LandmarkSensor::Jacobian(g.mean, l);
      nu[2 * j] = z[j].range_m - hx[0];
      nu[2 * j + 1] = WrapAngle(z[j].bearing_rad - hx[1]);
      r.block<2, 2>(2 * j, 2 * j) = sensor.NoiseCovariance(hx[0]);
    }
    const Eigen::Matrix4d s = h * g.cov * h.transpose() + r;
    return nu.dot(s.inverse() * nu);
  }
};

// D^2 of eq. 3 is the joint innovation of all matched pairs: the sequential updates reproduce it for a
// (nearly) linear model, with one EKF step or with the iterated batch.
TEST(MeasurementUpdateTest, MatchedNisEqualsJointInnovation) {
  const JointFixture f;
  const double joint = f.JointNis();
  for (int iterations : {1, 3}) {
    MeasurementUpdateParams params;
    params.iterations = iterations;
    Gaussian g = f.Prior();
    const MeasurementFit fit = UpdateWithObservations(f.sensor, f.z, params, &g);
    ASSERT_EQ(fit.n_matched, 2);
    EXPECT_NEAR(fit.matched_nis, joint, 1e-3 * joint) << "iterations " << iterations;
  }
}

// update_state = false only skips the state update: the fit (and its D^2) is the same as with the update.
TEST(MeasurementUpdateTest, FitWithoutUpdateEqualsJointInnovation) {
  const JointFixture f;
  const double joint = f.JointNis();
  MeasurementUpdateParams params;
  Gaussian g = f.Prior(), h = f.Prior();
  const MeasurementFit without = UpdateWithObservations(f.sensor, f.z, params, &g, false);
  const MeasurementFit with = UpdateWithObservations(f.sensor, f.z, params, &h, true);
  ASSERT_EQ(without.n_matched, 2);
  EXPECT_NEAR(without.matched_nis, joint, 1e-3 * joint);
  EXPECT_NEAR(without.mahalanobis_sq, with.mahalanobis_sq, 1e-3 * joint);
}

// The iterated EKF (iterations > 1) ends closer to the true pose than a single update when the
// prior is 0.3 m and 15 degrees off.
TEST(MeasurementUpdateTest, IteratedEkfConvergesCloser) {
  const CollisionMap map(World{Bounds{0, 10, 0, 10}, {}});
  SensorParams sp;
  sp.range_m = 3.0;
  sp.sigma_range_m = 0.01;
  sp.sigma_bearing_rad = 0.005;
  const LandmarkSensor sensor({{1, Vec2(6.0, 5.2)}, {2, Vec2(5.0, 6.1)}, {3, Vec2(4.1, 4.4)}, {4, Vec2(5.5, 3.9)}}, sp,
                              map);
  const Pose truth(5.0, 5.0, 0.2);
  std::vector<LandmarkObservation> z;
  sensor.Observe(truth, &z);
  ASSERT_EQ(z.size(), 4u);
  int better = 0, cases = 0;
  for (int k = 0; k < 8; ++k) {
    const double a = k * kPi / 4;
    Gaussian prior;
    prior.mean = Pose(5.0 + 0.3 * std::cos(a), 5.0 + 0.3 * std::sin(a), 0.2 + (k % 2 ? 1 : -1) * DegToRad(15));
    prior.cov = Mat3::Zero();
    prior.cov.diagonal() << 0.3 * 0.3, 0.3 * 0.3, std::pow(DegToRad(15), 2);
    const auto error = [&](const Gaussian& g) {
      return (Position(g.mean) - Position(truth)).norm() + std::abs(WrapAngle(g.mean[2] - truth[2]));
    };
    MeasurementUpdateParams single;
    single.iterations = 1;
    MeasurementUpdateParams iterated = single;
    iterated.iterations = 10;
    Gaussian g1 = prior, g10 = prior;
    const MeasurementFit f1 = UpdateWithObservations(sensor, z, single, &g1);
    const MeasurementFit f10 = UpdateWithObservations(sensor, z, iterated, &g10);
    ASSERT_EQ(f1.n_matched, 4) << k;
    ASSERT_EQ(f10.n_matched, 4) << k;
    ++cases;
    better += error(g10) < 0.2 * error(g1);
    EXPECT_LT(error(g10), 1e-3) << k;  // noise-free data and a broad prior: close to the truth
    // Sanity of the result: a valid covariance.
    EXPECT_EQ(Eigen::LLT<Mat3>(g10.cov).info(), Eigen::Success);
  }
  EXPECT_EQ(better, cases);
}

}  // namespace
