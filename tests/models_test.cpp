// Motion and sensor models: eq. 10 (unicycle) and eq. 11 (landmark range/bearing), their Jacobians,
// noise covariances and sampling, and the exact and margin-aware landmark visibility.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace {

using namespace m3p;

Polygon Rect(double x0, double y0, double x1, double y1) {
  return Polygon{"rect", {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)}};
}

// Independent reference wrap to [-pi, pi).
double RefWrap(double a) {
  while (a >= kPi) a -= 2.0 * kPi;
  while (a < -kPi) a += 2.0 * kPi;
  return a;
}

Pose RandomPose(Rng& rng) { return Pose(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-kPi, kPi)); }

// ---------------------------------------------------------------------------------------------
// Unicycle (eq. 10)

// Propagate follows eq. 10 on known values, with and without noise.
TEST(UnicycleTest, PropagateKnownAnswers) {
  UnicycleParams p;
  p.dt_s = 0.1;
  const UnicycleModel m(p);
  Pose x = m.Propagate(Pose(0, 0, 0), Control(0.5, 0.0));
  EXPECT_NEAR(x[0], 0.05, 1e-15);
  EXPECT_NEAR(x[1], 0.0, 1e-15);
  EXPECT_NEAR(x[2], 0.0, 1e-15);
  x = m.Propagate(Pose(1, 2, kPi / 2), Control(1.0, 0.0));
  EXPECT_NEAR(x[0], 1.0, 1e-15);
  EXPECT_NEAR(x[1], 2.1, 1e-15);
  x = m.Propagate(Pose(1, 2, 0.5), Control(0.4, 0.2));
  EXPECT_NEAR(x[0], 1.0 + 0.04 * 0.8775825618903728, 1e-15);
  EXPECT_NEAR(x[1], 2.0 + 0.04 * 0.479425538604203, 1e-15);
  EXPECT_NEAR(x[2], 0.52, 1e-15);
  // Noise enters as (V + n_v, omega + n_omega).
  x = m.Propagate(Pose(1, 2, 0.5), Control(0.4, 0.2), Vec2(0.1, -0.05));
  EXPECT_NEAR(x[0], 1.0 + 0.05 * 0.8775825618903728, 1e-15);
  EXPECT_NEAR(x[1], 2.0 + 0.05 * 0.479425538604203, 1e-15);
  EXPECT_NEAR(x[2], 0.515, 1e-15);
  // Heading is driven by noise even with zero control.
  x = m.Propagate(Pose(0, 0, 0), Control(0.0, 0.0), Vec2(0.0, 0.3));
  EXPECT_NEAR(x[2], 0.03, 1e-15);
  EXPECT_NEAR(x[0], 0.0, 1e-15);
}

// Headings wrap to [-pi, pi) across the +-pi seam in both directions.
TEST(UnicycleTest, PropagateWrapsHeading) {
  const UnicycleModel m(UnicycleParams{});
  Pose x = m.Propagate(Pose(0, 0, 3.1), Control(0.0, 0.6));
  EXPECT_NEAR(x[2], 3.16 - 2 * kPi, 1e-12);
  x = m.Propagate(Pose(0, 0, -3.1), Control(0.0, -0.6));
  EXPECT_NEAR(x[2], -3.16 + 2 * kPi, 1e-12);
  for (double a : {kPi, -kPi, 3 * kPi, 7.5, -7.5, 100.0, -1e-17, 0.0}) {
    const double w = WrapAngle(a);
    EXPECT_GE(w, -kPi);
    EXPECT_LT(w, kPi);
    EXPECT_NEAR(std::remainder(w - a, 2 * kPi), 0.0, 1e-12);
  }
  EXPECT_EQ(WrapAngle(kPi), -kPi);
}

// StateJacobian and NoiseJacobian match central finite differences of Propagate.
TEST(UnicycleTest, JacobiansMatchFiniteDifferences) {
  const UnicycleModel m(UnicycleParams{});
  Rng rng(StreamKey(21, StreamPurpose::kMonteCarlo));
  const double h = 1e-6;
  for (int n = 0; n < 200; ++n) {
    const Pose x = RandomPose(rng);
    const Control u(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.6, 0.6));
    const auto diff = [](const Pose& a, const Pose& b) {
      Pose d = a - b;
      d[2] = RefWrap(d[2]);
      return d;
    };
    Mat3 a_fd;
    for (int j = 0; j < 3; ++j) {
      Pose xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      a_fd.col(j) = diff(m.Propagate(xp, u), m.Propagate(xm, u)) / (2 * h);
    }
    Mat32 g_fd;
    for (int j = 0; j < 2; ++j) {
      Vec2 wp = Vec2::Zero(), wm = Vec2::Zero();
      wp[j] = h;
      wm[j] = -h;
      g_fd.col(j) = diff(m.Propagate(x, u, wp), m.Propagate(x, u, wm)) / (2 * h);
    }
    EXPECT_LT((m.StateJacobian(x, u) - a_fd).cwiseAbs().maxCoeff(), 1e-6) << "n=" << n;
    EXPECT_LT((m.NoiseJacobian(x) - g_fd).cwiseAbs().maxCoeff(), 1e-6) << "n=" << n;
  }
}

// NoiseCovariance is diag((eta |u| + sigma)^2), using |V| and |omega|.
TEST(UnicycleTest, NoiseCovarianceFormula) {
  UnicycleParams p;
  p.sigma_v_mps = 0.02;
  p.eta_v = 0.1;
  p.sigma_omega_radps = 0.03;
  p.eta_omega = 0.2;
  const UnicycleModel m(p);
  for (const Control& u : {Control(0.4, -0.5), Control(-0.4, 0.5), Control(0.0, 0.0)}) {
    const Mat2 q = m.NoiseCovariance(u);
    const double sv = 0.1 * std::abs(u[0]) + 0.02, so = 0.2 * std::abs(u[1]) + 0.03;
    EXPECT_NEAR(q(0, 0), sv * sv, 1e-15);
    EXPECT_NEAR(q(1, 1), so * so, 1e-15);
    EXPECT_EQ(q(0, 1), 0.0);
    EXPECT_EQ(q(1, 0), 0.0);
  }
}

// SampleNoise draws have the sample covariance NoiseCovariance(u) (within 5%) and zero mean.
TEST(UnicycleTest, SampleNoiseStatistics) {
  UnicycleParams p;
  p.sigma_v_mps = 0.02;
  p.eta_v = 0.1;
  p.sigma_omega_radps = 0.01;
  p.eta_omega = 0.05;
  const UnicycleModel m(p);
  const Control u(0.3, -0.4);
  const Mat2 q = m.NoiseCovariance(u);
  Rng rng(StreamKey(22, StreamPurpose::kMonteCarlo));
  const int n = 200000;
  Vec2 sum = Vec2::Zero();
  Mat2 sq = Mat2::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec2 w = m.SampleNoise(u, rng);
    sum += w;
    sq += w * w.transpose();
  }
  const Vec2 mean = sum / n;
  const Mat2 cov = sq / n - mean * mean.transpose();
  EXPECT_NEAR(cov(0, 0) / q(0, 0), 1.0, 0.05);
  EXPECT_NEAR(cov(1, 1) / q(1, 1), 1.0, 0.05);
  EXPECT_LT(std::abs(cov(0, 1)) / std::sqrt(q(0, 0) * q(1, 1)), 0.02);
  EXPECT_LT(std::abs(mean[0]), 5 * std::sqrt(q(0, 0) / n));
  EXPECT_LT(std::abs(mean[1]), 5 * std::sqrt(q(1, 1) / n));
}

// WithinLimits accepts |V| <= v_max and |omega| <= omega_max and rejects beyond.
TEST(UnicycleTest, WithinLimits) {
  const UnicycleModel m(UnicycleParams{});
  EXPECT_TRUE(m.WithinLimits(Control(0.5, -0.6)));
  EXPECT_TRUE(m.WithinLimits(Control(-0.5, 0.6)));
  EXPECT_FALSE(m.WithinLimits(Control(0.51, 0.0)));
  EXPECT_FALSE(m.WithinLimits(Control(0.0, -0.61)));
}

// ---------------------------------------------------------------------------------------------
// Landmark sensor (eq. 11)

// World: a wall x in [4, 4.2], y in [2, 8]; L0 left of the wall, L1 behind it, L2 on its left face,
// L3 a look-alike of L0 in the right half.
World SensorWorld() { return World{Bounds{0, 10, 0, 10}, {Rect(4.0, 2.0, 4.2, 8.0)}}; }
std::vector<Landmark> SensorLandmarks() {
  return {{1, Vec2(2, 5)}, {2, Vec2(5, 5)}, {3, Vec2(4.0, 3.0)}, {1, Vec2(8, 8)}};
}

// The geometry tests below place landmarks within centimetres of the robot: no near limit unless a test
// sets one (LandmarkSensorTest.NearLimit).
SensorParams Params(double range, double half_fov = kPi) {
  SensorParams s;
  s.range_m = range;
  s.min_range_m = 0.0;
  s.half_fov_rad = half_fov;
  return s;
}

// Measure returns range and bearing relative to the heading, wrapped across +-pi.
TEST(LandmarkSensorTest, MeasureKnownAnswers) {
  Vec2 z = LandmarkSensor::Measure(Pose(0, 0, kPi / 2), Vec2(1, 1));
  EXPECT_NEAR(z[0], std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(z[1], -kPi / 4, 1e-15);
  z = LandmarkSensor::Measure(Pose(1, 1, 0), Vec2(4, 5));
  EXPECT_NEAR(z[0], 5.0, 1e-15);
  EXPECT_NEAR(z[1], std::atan2(4.0, 3.0), 1e-15);
  // Landmark behind-left of a robot heading -3 rad: raw bearing 3.04 + 3 = 6.04 wraps to -0.243.
  z = LandmarkSensor::Measure(Pose(0, 0, -3.0), Vec2(-1, 0.1));
  EXPECT_NEAR(z[1], std::atan2(0.1, -1.0) + 3.0 - 2 * kPi, 1e-12);
  EXPECT_GE(z[1], -kPi);
  // Heading +3, landmark at bearing -3.04 in the world: -6.04 wraps to +0.243.
  z = LandmarkSensor::Measure(Pose(0, 0, 3.0), Vec2(-1, -0.1));
  EXPECT_NEAR(z[1], std::atan2(-0.1, -1.0) - 3.0 + 2 * kPi, 1e-12);
  EXPECT_LT(z[1], kPi);
}

// Jacobian matches central finite differences of Measure (bearing differences wrapped).
TEST(LandmarkSensorTest, JacobianMatchesFiniteDifferences) {
  Rng rng(StreamKey(23, StreamPurpose::kMonteCarlo));
  const double h = 1e-6;
  for (int n = 0; n < 200; ++n) {
    const Pose x = RandomPose(rng);
    const double ang = rng.Uniform(-kPi, kPi), dist = rng.Uniform(0.5, 3.0);
    const Vec2 l = Position(x) + dist * Vec2(std::cos(ang), std::sin(ang));
    Mat23 fd;
    for (int j = 0; j < 3; ++j) {
      Pose xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      const Vec2 zp = LandmarkSensor::Measure(xp, l), zm = LandmarkSensor::Measure(xm, l);
      fd(0, j) = (zp[0] - zm[0]) / (2 * h);
      fd(1, j) = RefWrap(zp[1] - zm[1]) / (2 * h);
    }
    EXPECT_LT((LandmarkSensor::Jacobian(x, l) - fd).cwiseAbs().maxCoeff(), 1e-6) << "n=" << n;
  }
}

// NoiseCovariance is eq. 11's diag((eta_r d + sigma_r)^2, (eta_theta d + sigma_theta)^2).
TEST(LandmarkSensorTest, NoiseCovarianceWithEtaTerms) {
  const CollisionMap map(SensorWorld());
  SensorParams sp = Params(2.0);
  sp.sigma_range_m = 0.05;
  sp.sigma_bearing_rad = 0.01;
  sp.eta_range = 0.1;
  sp.eta_bearing = 0.02;
  const LandmarkSensor sensor(SensorLandmarks(), sp, map);
  for (double d : {0.0, 1.0, 3.0}) {
    const Mat2 r = sensor.NoiseCovariance(d);
    EXPECT_NEAR(r(0, 0), std::pow(0.1 * d + 0.05, 2), 1e-15);
    EXPECT_NEAR(r(1, 1), std::pow(0.02 * d + 0.01, 2), 1e-15);
    EXPECT_EQ(r(0, 1), 0.0);
    EXPECT_EQ(r(1, 0), 0.0);
  }
}

// The near limit (SensorParams::min_range_m): a landmark nearer than it is not sensed, and a mode
// whose margin straddles it predicts the landmark as only maybe visible (never certain, so its absence
// is not charged), while one whose whole margin disk is inside it predicts nothing.
TEST(LandmarkSensorTest, NearLimit) {
  const CollisionMap map(SensorWorld());
  SensorParams sp = Params(2.0);
  sp.min_range_m = 0.3;
  const LandmarkSensor sensor(SensorLandmarks(), sp, map);
  EXPECT_FALSE(sensor.IsVisible(Pose(2, 5.2, 0), 0));  // 0.2 m
  EXPECT_FALSE(sensor.IsVisible(Pose(2, 5.29, 0), 0));
  EXPECT_TRUE(sensor.IsVisible(Pose(2, 5.31, 0), 0));
  EXPECT_TRUE(sensor.IsVisible(Pose(2, 6.9, 0), 0));
  std::vector<LandmarkObservation> z;
  sensor.Observe(Pose(2.1, 5.0, 0), &z);  // L0 0.1 m away, nothing else within 2 m
  EXPECT_TRUE(z.empty());
  auto visibility = [&](const Pose& x, double margin) {
    std::vector<PredictedLandmark> p;
    sensor.PredictVisible(x, margin, 0.02, &p);
    for (const PredictedLandmark& q : p)
      if (q.landmark == 0) return q.visibility;
    return Visibility::kNo;
  };
  EXPECT_EQ(visibility(Pose(2, 5.5, 0), 0.1), Visibility::kYes);    // 0.5 m: the margin disk is clear of the limit
  EXPECT_EQ(visibility(Pose(2, 5.35, 0), 0.1), Visibility::kMaybe); // 0.35 m: the disk reaches 0.25 m
  EXPECT_EQ(visibility(Pose(2, 5.25, 0), 0.1), Visibility::kMaybe); // 0.25 m: the disk reaches 0.35 m
  EXPECT_EQ(visibility(Pose(2, 5.15, 0), 0.1), Visibility::kNo);    // 0.15 m: the whole disk is inside
  // Without a near limit a landmark beside the mean is certain, as before.
  SensorParams none = Params(2.0);
  none.min_range_m = 0.0;
  const LandmarkSensor plain(SensorLandmarks(), none, map);
  EXPECT_TRUE(plain.IsVisible(Pose(2.1, 5.0, 0), 0));
  std::vector<PredictedLandmark> p;
  plain.PredictVisible(Pose(2.05, 5.0, 0), 0.1, 0.02, &p);
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(p[0].visibility, Visibility::kYes);
}

// Exact visibility: range limit, field of view, line of sight, wall-mounted landmarks.
TEST(LandmarkSensorTest, ExactVisibility) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor omni(SensorLandmarks(), Params(2.0), map);
  // Range.
  EXPECT_FALSE(omni.IsVisible(Pose(2, 2.5, 0), 0));   // 2.5 m
  EXPECT_TRUE(omni.IsVisible(Pose(2, 3.1, 0), 0));    // 1.9 m
  EXPECT_TRUE(omni.IsVisible(Pose(2, 3.1, 2.0), 0));  // omnidirectional: heading is irrelevant
  // Field of view of +-60 degrees.
  const LandmarkSensor fov(SensorLandmarks(), Params(2.0, DegToRad(60)), map);
  EXPECT_TRUE(fov.IsVisible(Pose(1, 5, 0), 0));
  EXPECT_TRUE(fov.IsVisible(Pose(1, 5, DegToRad(55)), 0));
  EXPECT_TRUE(fov.IsVisible(Pose(1, 5, DegToRad(-55)), 0));
  EXPECT_FALSE(fov.IsVisible(Pose(1, 5, DegToRad(65)), 0));
  EXPECT_FALSE(fov.IsVisible(Pose(1, 5, kPi / 2), 0));
  EXPECT_FALSE(fov.IsVisible(Pose(3, 5, 0), 0));  // behind the robot
  EXPECT_TRUE(fov.IsVisible(Pose(3, 5, kPi - 0.1), 0));
  EXPECT_TRUE(fov.IsVisible(Pose(3, 5, -kPi + 0.1), 0));  // across the +-pi seam
  // Line of sight: L1 is 1.5 m away behind the wall; L0 is 1.5 m away in the open.
  EXPECT_FALSE(omni.IsVisible(Pose(3.5, 5, 0), 1));
  EXPECT_TRUE(omni.IsVisible(Pose(3.5, 5, 0), 0));
  EXPECT_TRUE(omni.IsVisible(Pose(5.5, 5, 0), 1));  // same landmark from its own side
  // A landmark on the wall's left face is visible from the left, not through the wall.
  EXPECT_TRUE(omni.IsVisible(Pose(3, 3, 0), 2));
  EXPECT_TRUE(omni.IsVisible(Pose(3.5, 2.5, 0), 2));
  EXPECT_FALSE(omni.IsVisible(Pose(5, 3, 0), 2));
}

// Observe reports exactly the visible landmarks (in index order) with noise-free h(x, 0).
TEST(LandmarkSensorTest, ObserveReturnsVisibleLandmarks) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor sensor(SensorLandmarks(), Params(2.0), map);
  std::vector<LandmarkObservation> z;
  sensor.Observe(Pose(3, 4, 0.3), &z);
  ASSERT_EQ(z.size(), 2u);  // L0 and L2 (both at sqrt 2); L1 is behind the wall
  EXPECT_EQ(z[0].id, 1);
  EXPECT_EQ(z[1].id, 3);
  EXPECT_NEAR(z[0].range_m, std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(z[0].bearing_rad, 3 * kPi / 4 - 0.3, 1e-12);
  EXPECT_NEAR(z[1].range_m, std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(z[1].bearing_rad, -kPi / 4 - 0.3, 1e-12);
  sensor.Observe(Pose(6, 7, 0), &z);  // nothing within 2 m in clear sight: L1 at 2.24 m, L3 at 2.24 m
  EXPECT_TRUE(z.empty());
  // Random poses: Observe == {i : IsVisible(i)}, ordered, with Measure's values.
  Rng rng(StreamKey(24, StreamPurpose::kMonteCarlo));
  std::vector<int> vis;
  int nonempty = 0;
  for (int n = 0; n < 2000; ++n) {
    const Pose x(rng.Uniform(0, 10), rng.Uniform(0, 10), rng.Uniform(-kPi, kPi));
    sensor.Observe(x, &z);
    sensor.VisibleLandmarks(x, &vis);
    std::vector<int> expected;
    for (int i = 0; i < 4; ++i)
      if (sensor.IsVisible(x, i)) expected.push_back(i);
    ASSERT_EQ(vis, expected);
    ASSERT_EQ(z.size(), expected.size());
    for (std::size_t k = 0; k < z.size(); ++k) {
      const Vec2 l = sensor.landmarks()[expected[k]].position;
      EXPECT_EQ(z[k].id, sensor.landmarks()[expected[k]].id);
      EXPECT_NEAR(z[k].range_m, std::hypot(l.x() - x[0], l.y() - x[1]), 1e-12);
      EXPECT_NEAR(z[k].bearing_rad, RefWrap(std::atan2(l.y() - x[1], l.x() - x[0]) - x[2]), 1e-12);
    }
    nonempty += !z.empty();
  }
  EXPECT_GT(nonempty, 200);
}

// ObserveNoisy errors have zero mean and the standard deviations of R (eq. 11 with eta terms).
TEST(LandmarkSensorTest, ObserveNoisyStatisticsMatchR) {
  const CollisionMap map(World{Bounds{0, 10, 0, 10}, {}});
  SensorParams sp = Params(3.0);
  sp.sigma_range_m = 0.05;
  sp.sigma_bearing_rad = 0.02;
  sp.eta_range = 0.05;
  sp.eta_bearing = 0.01;
  const LandmarkSensor sensor({{4, Vec2(6.5, 5.8)}}, sp, map);
  const Pose x(5, 5, 3.0);  // bearing near the seam: errors must be wrapped
  const Vec2 z0 = LandmarkSensor::Measure(x, Vec2(6.5, 5.8));
  const Mat2 r = sensor.NoiseCovariance(z0[0]);
  Rng rng(StreamKey(25, StreamPurpose::kMonteCarlo));
  const int n = 40000;
  double sr = 0, sr2 = 0, sb = 0, sb2 = 0;
  std::vector<LandmarkObservation> z;
  for (int i = 0; i < n; ++i) {
    sensor.ObserveNoisy(x, rng, &z);
    ASSERT_EQ(z.size(), 1u);
    ASSERT_EQ(z[0].id, 4);
    ASSERT_GE(z[0].bearing_rad, -kPi);
    ASSERT_LT(z[0].bearing_rad, kPi);
    const double er = z[0].range_m - z0[0], eb = RefWrap(z[0].bearing_rad - z0[1]);
    sr += er;
    sr2 += er * er;
    sb += eb;
    sb2 += eb * eb;
  }
  const double std_r = std::sqrt(r(0, 0)), std_b = std::sqrt(r(1, 1));
  EXPECT_LT(std::abs(sr / n), 5 * std_r / std::sqrt(n));
  EXPECT_LT(std::abs(sb / n), 5 * std_b / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(sr2 / n) / std_r, 1.0, 0.03);
  EXPECT_NEAR(std::sqrt(sb2 / n) / std_b, 1.0, 0.03);
}

const PredictedLandmark* Find(const std::vector<PredictedLandmark>& v, int landmark) {
  for (const PredictedLandmark& p : v)
    if (p.landmark == landmark) return &p;
  return nullptr;
}

// PredictVisible near the range limit: kYes inside range - margin, kMaybe within the margin, omitted beyond.
TEST(LandmarkSensorTest, PredictVisibleRangeMargin) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor sensor(SensorLandmarks(), Params(2.0), map);
  std::vector<PredictedLandmark> pv;
  sensor.PredictVisible(Pose(2, 4, 0), 0.2, 0.05, &pv);  // L0 at 1.0 m
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kYes);
  EXPECT_EQ(Find(pv, 0)->id, 1);
  EXPECT_EQ(Find(pv, 1), nullptr);                         // L1 deep behind the wall (3.2 m, beyond range anyway)
  sensor.PredictVisible(Pose(2, 3.1, 0), 0.2, 0.05, &pv);  // 1.9 m: inside range, within the margin
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
  sensor.PredictVisible(Pose(2, 2.9, 0), 0.2, 0.05, &pv);  // 2.1 m: beyond range, within the margin
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
  sensor.PredictVisible(Pose(2, 2.7, 0), 0.2, 0.05, &pv);  // 2.3 m: beyond range + margin
  EXPECT_EQ(Find(pv, 0), nullptr);
  // Output is sorted by landmark index.
  sensor.PredictVisible(Pose(3, 4, 0), 0.2, 0.05, &pv);
  for (std::size_t k = 1; k < pv.size(); ++k) EXPECT_LT(pv[k - 1].landmark, pv[k].landmark);
}

// PredictVisible near the edge of a limited field of view: the heading margin makes it kMaybe.
TEST(LandmarkSensorTest, PredictVisibleFieldOfViewMargin) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor sensor(SensorLandmarks(), Params(2.0, DegToRad(60)), map);
  std::vector<PredictedLandmark> pv;
  sensor.PredictVisible(Pose(1, 5, 0), 0.05, 0.05, &pv);  // bearing 0
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kYes);
  sensor.PredictVisible(Pose(1, 5, DegToRad(58)), 0.05, 0.05, &pv);  // bearing -58 deg: within slack
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
  sensor.PredictVisible(Pose(1, 5, DegToRad(62)), 0.05, 0.05, &pv);  // -62 deg: outside, within slack
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
  sensor.PredictVisible(Pose(1, 5, DegToRad(90)), 0.05, 0.05, &pv);  // far outside
  EXPECT_EQ(Find(pv, 0), nullptr);
}

// PredictVisible near a shadow boundary (robot beside a wall corner) is kMaybe; deep in shadow, omitted.
TEST(LandmarkSensorTest, PredictVisibleShadowMargin) {
  // Wall x in [4, 4.2], y in [3, 5.5]; landmark L at (5, 5). From x = 3 the sight line grazes the
  // corner (4.2, 5.5) when the robot is at y = 6.25.
  const CollisionMap map(World{Bounds{0, 10, 0, 10}, {Rect(4.0, 3.0, 4.2, 5.5)}});
  const LandmarkSensor sensor({{7, Vec2(5, 5)}}, Params(4.0), map);
  std::vector<PredictedLandmark> pv;
  const double m = 0.1;
  // Well clear of the corner (0.31 m from the sight line).
  ASSERT_TRUE(sensor.IsVisible(Pose(3, 7.5, 0), 0));
  sensor.PredictVisible(Pose(3, 7.5, 0), m, 0.05, &pv);
  ASSERT_EQ(pv.size(), 1u);
  EXPECT_EQ(pv[0].visibility, Visibility::kYes);
  // Visible, but the sight line passes 17 mm from the corner.
  ASSERT_TRUE(sensor.IsVisible(Pose(3, 6.3, 0), 0));
  sensor.PredictVisible(Pose(3, 6.3, 0), m, 0.05, &pv);
  ASSERT_EQ(pv.size(), 1u);
  EXPECT_EQ(pv[0].visibility, Visibility::kMaybe);
  // Blocked at the mean, but visible from a lateral offset within the margin.
  ASSERT_FALSE(sensor.IsVisible(Pose(3, 6.2, 0), 0));
  sensor.PredictVisible(Pose(3, 6.2, 0), m, 0.05, &pv);
  ASSERT_EQ(pv.size(), 1u);
  EXPECT_EQ(pv[0].visibility, Visibility::kMaybe);
  // Deep in the shadow.
  ASSERT_FALSE(sensor.IsVisible(Pose(3, 4.5, 0), 0));
  sensor.PredictVisible(Pose(3, 4.5, 0), m, 0.05, &pv);
  EXPECT_TRUE(pv.empty());
  // With margin 0 the prediction is the exact answer.
  sensor.PredictVisible(Pose(3, 6.3, 0), 0.0, 0.0, &pv);
  ASSERT_EQ(pv.size(), 1u);
  EXPECT_EQ(pv[0].visibility, Visibility::kYes);
  sensor.PredictVisible(Pose(3, 6.2, 0), 0.0, 0.0, &pv);
  EXPECT_TRUE(pv.empty());
}

// With zero margins PredictVisible equals exact visibility (all kYes), for omni and limited-FOV sensors.
TEST(LandmarkSensorTest, PredictVisibleZeroMarginIsExact) {
  const CollisionMap map(SensorWorld());
  for (double half_fov : {kPi, DegToRad(60)}) {
    const LandmarkSensor sensor(SensorLandmarks(), Params(2.0, half_fov), map);
    Rng rng(StreamKey(26, StreamPurpose::kMonteCarlo));
    std::vector<PredictedLandmark> pv;
    std::vector<int> vis;
    int seen = 0;
    for (int n = 0; n < 5000; ++n) {
      const Pose x(rng.Uniform(0, 10), rng.Uniform(0, 10), rng.Uniform(-kPi, kPi));
      sensor.PredictVisible(x, 0.0, 0.0, &pv);
      sensor.VisibleLandmarks(x, &vis);
      std::vector<int> predicted;
      for (const PredictedLandmark& p : pv) {
        predicted.push_back(p.landmark);
        EXPECT_EQ(p.visibility, Visibility::kYes);
        EXPECT_EQ(p.id, sensor.landmarks()[p.landmark].id);
      }
      ASSERT_EQ(predicted, vis) << "x=(" << x[0] << ", " << x[1] << ", " << x[2] << ")";
      seen += !vis.empty();
    }
    EXPECT_GT(seen, 500);
  }
}

// Soundness of the margins on random poses of the test world (omnidirectional sensor): a kYes landmark
// is visible from every sampled pose within the margins, and an omitted landmark from none of them
// (poses inside obstacles excluded).
TEST(LandmarkSensorTest, PredictVisibleMarginsAreSound) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor sensor(SensorLandmarks(), Params(2.0), map);
  Rng rng(StreamKey(27, StreamPurpose::kMonteCarlo));
  std::vector<PredictedLandmark> pv;
  int yes_violations = 0, omitted_violations = 0, yes_count = 0, maybe_count = 0;
  for (int n = 0; n < 3000; ++n) {
    const Pose x(rng.Uniform(0, 10), rng.Uniform(0, 10), rng.Uniform(-kPi, kPi));
    if (map.IsPointBlocked(Position(x))) continue;
    const double mm = rng.Uniform(0.05, 0.3), mr = rng.Uniform(0.02, 0.1);
    sensor.PredictVisible(x, mm, mr, &pv);
    for (int s = 0; s < 40; ++s) {
      const double ang = rng.Uniform(-kPi, kPi), rad = mm * std::sqrt(rng.Uniform01());
      const Pose y(x[0] + rad * std::cos(ang), x[1] + rad * std::sin(ang), WrapAngle(x[2] + rng.Uniform(-mr, mr)));
      if (map.IsPointBlocked(Position(y))) continue;
      for (int i = 0; i < 4; ++i) {
        const PredictedLandmark* p = Find(pv, i);
        const bool vis = sensor.IsVisible(y, i);
        if (p && p->visibility == Visibility::kYes && !vis) ++yes_violations;
        if (!p && vis) ++omitted_violations;
      }
    }
    for (const PredictedLandmark& p : pv) (p.visibility == Visibility::kYes ? yes_count : maybe_count)++;
  }
  EXPECT_GT(yes_count, 300);
  EXPECT_GT(maybe_count, 100);
  EXPECT_EQ(yes_violations, 0);
  EXPECT_EQ(omitted_violations, 0);
}

// Field-of-view margin: a position offset m at distance d turns the bearing by up to asin(m / d)
// (any angle once m >= d), so a landmark predicted kYes must stay inside the field of view from
// every position within the margin.
TEST(LandmarkSensorTest, PredictVisibleFieldOfViewMarginIsSound) {
  const CollisionMap map(SensorWorld());
  const LandmarkSensor sensor(SensorLandmarks(), Params(2.0, DegToRad(60)), map);
  std::vector<PredictedLandmark> pv;
  // L0 at (2, 5) seen from (1, 5) at bearing -0.5736 rad; margin 0.5 m, no heading margin.
  // slack(atan) = 0.4636 puts it 0.01 rad inside the certain cone, but from the tangent point
  // (1.25, 5.433) of the margin disk the bearing is -0.5736 - asin(0.5) = -1.097 < -60 deg.
  const Pose x(1, 5, 0.5736);
  sensor.PredictVisible(x, 0.5, 0.0, &pv);
  const Pose y(1.0 + 0.99 * 0.25, 5.0 + 0.99 * 0.433, 0.5736);
  ASSERT_LT((Position(y) - Position(x)).norm(), 0.5);
  ASSERT_FALSE(sensor.IsVisible(y, 0));
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
  // A landmark closer than the margin can be at any bearing: never certain under a limited FOV.
  // L0 0.1 m ahead, margin 0.15 m: atan2(0.15, 0.1) = 0.98 rad < 60 deg, so it is reported kYes, yet
  // from (2.04, 5), 0.14 m away, the landmark is behind the robot.
  sensor.PredictVisible(Pose(1.9, 5, 0.0), 0.15, 0.0, &pv);
  ASSERT_FALSE(sensor.IsVisible(Pose(2.04, 5, 0.0), 0));
  ASSERT_NE(Find(pv, 0), nullptr);
  EXPECT_EQ(Find(pv, 0)->visibility, Visibility::kMaybe);
}

// Shadow margin: a landmark blocked at the mean but visible from some free position within the margin
// must not be omitted (omitted means certainly invisible).
TEST(LandmarkSensorTest, PredictVisibleShadowOmissionIsSound) {
  {
    // (1) Wall x in [4, 4.2]; L1 at (5, 5) behind it; mean (3.8, 5) touching the wall with margin 0.5.
    const CollisionMap map(SensorWorld());
    const LandmarkSensor sensor(SensorLandmarks(), Params(2.0), map);
    ASSERT_FALSE(map.IsPointBlocked(Vec2(4.25, 5)));
    ASSERT_TRUE(sensor.IsVisible(Pose(4.25, 5, 0), 1));  // 0.45 m from the mean, beyond the wall
    std::vector<PredictedLandmark> pv;
    sensor.PredictVisible(Pose(3.8, 5, 0), 0.5, 0.05, &pv);
    EXPECT_NE(Find(pv, 1), nullptr);
  }
  {
    // (2) Three thin pillars at x = 4 block the centre line and both lateral lines (margin 0.3) from
    // (2, 5) to the landmark at (6, 5), yet (2, 5.15) sees it between two pillars.
    const CollisionMap map(World{Bounds{0, 10, 0, 10},
                                 {Rect(4.0, 4.95, 4.02, 5.05), Rect(4.0, 5.1, 4.02, 5.2), Rect(4.0, 4.8, 4.02, 4.9)}});
    const LandmarkSensor sensor({{2, Vec2(6, 5)}}, Params(5.0), map);
    ASSERT_FALSE(sensor.IsVisible(Pose(2, 5, 0), 0));
    ASSERT_TRUE(sensor.IsVisible(Pose(2, 5.15, 0), 0));
    std::vector<PredictedLandmark> pv;
    sensor.PredictVisible(Pose(2, 5, 0), 0.3, 0.05, &pv);
    EXPECT_NE(Find(pv, 0), nullptr);
  }
}

}  // namespace
