// Lost detection: chi-square quantiles, the sliding-window test, no false alarm while a consistent
// EKF tracks the robot, and a prompt alarm after the robot is kidnapped.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/lost_detector.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace {

using namespace m3p;

// ChiSquareQuantile matches tabulated values; 0 degrees of freedom give +inf.
TEST(LostDetectorTest, ChiSquareQuantileKnownValues) {
  EXPECT_NEAR(ChiSquareQuantile(0.95, 2), 5.991, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 10), 23.209, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 1), 3.841, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.5, 2), 2.0 * std::log(2.0), 1e-9);  // exponential median
  EXPECT_NEAR(ChiSquareQuantile(0.999, 2), 13.816, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.9999, 2), 18.421, 1e-3);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 30), 50.892, 1e-3);
  EXPECT_EQ(ChiSquareQuantile(0.95, 0), std::numeric_limits<double>::infinity());
}

MeasurementFit Fit(double nis, int matched, int unexpected = 0, int missed = 0) {
  MeasurementFit f;
  f.matched_nis = nis;
  f.n_matched = matched;
  f.n_unexpected = unexpected;
  f.n_missed = missed;
  return f;
}

// The window statistic sums NIS + unmatched penalties with 2 dof per measurement, fires only when full.
TEST(LostDetectorTest, SlidingWindowStatistic) {
  LostDetectorParams p;
  p.window = 5;
  p.false_alarm_probability = 1e-4;  // the numbers below are for this bound
  LostDetector det(p);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(det.Add(Fit(100.0, 1)));  // huge, but the window is not full
  EXPECT_FALSE(det.Lost());
  det.Reset();
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(det.Add(Fit(2.0, 1)));
  EXPECT_DOUBLE_EQ(det.WindowStatistic(), 10.0);
  EXPECT_EQ(det.WindowDof(), 10);
  EXPECT_DOUBLE_EQ(det.Threshold(), ChiSquareQuantile(1.0 - 1e-4, 10));
  // Three unexplained measurements in the newest step: 4 x 2 + 3 x 13.82 over 8 + 6 dof.
  EXPECT_TRUE(det.Add(Fit(0.0, 0, 2, 1)));
  EXPECT_NEAR(det.WindowStatistic(), 8.0 + 3 * 13.82, 1e-12);
  EXPECT_EQ(det.WindowDof(), 14);
  EXPECT_GT(det.WindowStatistic(), ChiSquareQuantile(1.0 - 1e-4, 14));
  // The window slides: five calm steps push the bad one out.
  for (int i = 0; i < 4; ++i) det.Add(Fit(2.0, 1));
  EXPECT_TRUE(det.Lost());
  EXPECT_FALSE(det.Add(Fit(2.0, 1)));
  // Steps without any measurement have 0 dof and cannot raise the alarm.
  det.Reset();
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(det.Add(Fit(0.0, 0)));
  EXPECT_EQ(det.WindowDof(), 0);
}

// Area A: landmarks with IDs 1..8 on a ring of radius 2.5 about (6, 6) plus ID 20 at its centre.
// Area B: an exact copy about (20, 6) (look-alike). Area C: the same layout about (32, 6) with IDs 11..18, 30.
struct KidnapWorld {
  CollisionMap map{World{Bounds{0, 40, 0, 12}, {}}};
  UnicycleModel motion{UnicycleParams{}};
  std::unique_ptr<LandmarkSensor> sensor;
  KidnapWorld() {
    std::vector<Landmark> l;
    const auto ring = [&](const Vec2& c, int id0, int centre_id) {
      for (int k = 0; k < 8; ++k) l.push_back({id0 + k, c + 2.5 * Vec2(std::cos(k * kPi / 4), std::sin(k * kPi / 4))});
      l.push_back({centre_id, c});
    };
    ring(Vec2(6, 6), 1, 20);
    ring(Vec2(20, 6), 1, 20);
    ring(Vec2(32, 6), 11, 30);
    SensorParams sp;
    sp.range_m = 2.5;
    sp.sigma_range_m = 0.05;
    sp.sigma_bearing_rad = DegToRad(1.0);
    sp.eta_range = 0.01;
    sp.eta_bearing = 0.002;
    sensor = std::make_unique<LandmarkSensor>(l, sp, map);
  }
};

struct TrackResult {
  int false_alarms = 0;
  int detect_step = -1;  // steps after the kidnapping until the first alarm
  int updates_with_matches = 0;
};

// Tracks the robot on a circle of radius 1.5 m about (6, 6) for `steps`, then teleports it to
// `kidnap_to` (unknown to the filter) and keeps going for up to 50 steps.
TrackResult Track(const KidnapWorld& w, int steps, const Pose& kidnap_to, std::uint64_t seed) {
  Rng rng(StreamKey(seed, StreamPurpose::kKidnap));
  LostDetector det(LostDetectorParams{});
  MeasurementUpdateParams mp;
  Pose truth(7.5, 6.0, kPi / 2);
  Gaussian g;
  g.mean = truth;
  g.cov = Mat3::Zero();
  g.cov.diagonal() << 0.02 * 0.02, 0.02 * 0.02, 0.01 * 0.01;
  const Control u(0.3, 0.2);  // radius 1.5 m
  std::vector<LandmarkObservation> z;
  TrackResult r;
  for (int k = 0; k < steps + 50; ++k) {
    if (k == steps) truth = kidnap_to;
    truth = w.motion.Propagate(truth, u, w.motion.SampleNoise(u, rng));
    EkfPredict(w.motion, u, &g);
    w.sensor->ObserveNoisy(truth, rng, &z);
    const MeasurementFit fit = UpdateWithObservations(*w.sensor, z, mp, &g);
    r.updates_with_matches += fit.n_matched > 0;
    const bool lost = det.Add(fit);
    if (k < steps) {
      r.false_alarms += lost;
    } else if (lost) {
      r.detect_step = k - steps + 1;
      break;
    }
  }
  return r;
}

// A consistent EKF raises no alarm over 2000 steps of noisy driving among landmarks.
TEST(LostDetectorTest, NoFalseAlarmWhileTracking) {
  const KidnapWorld w;
  for (std::uint64_t seed : {1ull, 2ull}) {
    const TrackResult r = Track(w, 2000, Pose(7.5, 6.0, kPi / 2), seed);
    EXPECT_EQ(r.false_alarms, 0) << "seed " << seed;
    EXPECT_GT(r.updates_with_matches, 1900);
  }
}

// Kidnapped into the look-alike area at a pose that differs from the believed one (same IDs, wrong
// ranges and bearings), or into the area with different IDs: the detector fires within window + 3 steps.
TEST(LostDetectorTest, DetectsKidnapping) {
  const KidnapWorld w;
  const int window = LostDetectorParams{}.window;
  // After 2000 steps of 0.02 rad the filter believes the robot is 2.3 rad round its circle, near
  // (5.0, 7.1, -2.41); the look-alike pose corresponds to (6, 7.5, pi) in area A, 0.73 rad further back.
  const Pose lookalike(20.0, 7.5, kPi);
  const Pose different(33.5, 6.0, kPi / 2);
  for (std::uint64_t seed : {3ull, 4ull}) {
    const TrackResult a = Track(w, 2000, lookalike, seed);
    EXPECT_EQ(a.false_alarms, 0);
    ASSERT_GT(a.detect_step, 0) << "never detected (look-alike), seed " << seed;
    EXPECT_LE(a.detect_step, window + 3);
    const TrackResult b = Track(w, 2000, different, seed);
    EXPECT_EQ(b.false_alarms, 0);
    ASSERT_GT(b.detect_step, 0) << "never detected (different IDs), seed " << seed;
    EXPECT_LE(b.detect_step, window + 3);
  }
}

}  // namespace
