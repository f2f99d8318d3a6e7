// The particle filter's fast likelihood (pf.likelihood = fast): ParticleLikelihood::LinearizeAt's
// pair cost (known answers by hand, its agreement with the exact cost near the truth on
// six_corridor, its refusal of another scan), the polynomial sine and cosine it rotates with, and a
// filter that localizes with it. Its effect on whole-episode results is measured, not asserted
// (ALGORITHMS.md, "The fast likelihood").

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

TEST(ApproxSinCos, MatchesTheLibraryWithin1e11) {
  double worst = 0.0;
  const int n = 200000;
  for (int k = 0; k <= n; ++k) {
    const double a = -4.0 * kPi + 8.0 * kPi * k / n;
    double s = 0.0, c = 0.0;
    ApproxSinCos(a, &s, &c);
    worst = std::max({worst, std::abs(s - std::sin(a)), std::abs(c - std::cos(a))});
  }
  // The quadrant boundaries and the wrap, where a sign or a swap would show.
  for (double a : {0.0, -0.0, kPi / 4, -kPi / 4, kPi / 2, -kPi / 2, 3 * kPi / 4, kPi, -kPi, 1.5 * kPi, -1.5 * kPi,
                   2 * kPi, std::nextafter(kPi / 4, 1.0), std::nextafter(-kPi / 4, -1.0)}) {
    double s = 0.0, c = 0.0;
    ApproxSinCos(a, &s, &c);
    EXPECT_NEAR(s, std::sin(a), 1e-11) << a;
    EXPECT_NEAR(c, std::cos(a), 1e-11) << a;
  }
  EXPECT_LT(worst, 1e-11);
}

// One landmark, hand-computed: sigma_r 0.05 m, sigma_theta 1 degree, no eta, the kernel floor
// (0.02 m, 0.01 rad). From the origin heading 0, the landmark at (1, 0) observed at range 1.1 and
// bearing 0.05: the exact cost is 0.1^2 / (0.05^2 + 0.02^2) + 0.05^2 / (sigma_theta^2 + 0.02^2 + 0.01^2)
// = 6.55534...; the linearised one puts the endpoint at 1.1 (cos 0.05, sin 0.05), 0.10125 short of
// the landmark along the ray and 0.049979 across it: 0.10125^2 / 0.0029 + 0.049979^2 /
// (1.21 (sigma_theta^2 + 0.01^2) + 0.02^2) = 6.34295...
TEST(FastLikelihood, KnownAnswerOfOnePair) {
  World world;
  world.bounds = {-5, 5, -5, 5};
  const CollisionMap map(world);
  SensorParams sp;
  sp.min_range_m = 0.0;
  const LandmarkSensor sensor({{7, Vec2(1.0, 0.0)}}, sp, map);
  const MeasurementUpdateParams rules;
  const ParticleKernel floor{0.02, 0.01};
  const std::vector<LandmarkObservation> z{{7, 1.1, 0.05}};
  const Pose x(0.0, 0.0, 0.0);
  const MeasurementFit exact = ParticleLikelihood(sensor, rules, floor).Fit(z, x);
  ParticleLikelihood fast(sensor, rules, floor);
  EXPECT_FALSE(fast.linearized());
  fast.LinearizeAt(z);
  EXPECT_TRUE(fast.linearized());
  const MeasurementFit lin = fast.Fit(z, x);
  const double st2 = sp.sigma_bearing_rad * sp.sigma_bearing_rad;
  const double exact_cost = 0.01 / 0.0029 + 0.0025 / (st2 + 0.0004 + 0.0001);
  const double along = std::cos(0.05) - 1.1, across = -std::sin(0.05);  // d . u - r_o and u x d, d = (1, 0)
  const double lin_cost = along * along / 0.0029 + across * across / (1.21 * (st2 + 0.0001) + 0.0004);
  EXPECT_NEAR(exact_cost, 6.555343, 1e-5);
  EXPECT_NEAR(lin_cost, 6.342955, 1e-5);
  EXPECT_NEAR(exact.matched_nis, exact_cost, 1e-9);
  EXPECT_NEAR(lin.matched_nis, lin_cost, 1e-9);
  EXPECT_EQ(lin.n_matched, 1);
  EXPECT_DOUBLE_EQ(lin.mahalanobis_sq, lin.matched_nis);
  // Rotating the particle and the scan together changes nothing (the world-frame rotation of u_o).
  const Pose turned(0.0, 0.0, 0.7);
  const std::vector<LandmarkObservation> z_turned{{7, 1.1, 0.05 - 0.7}};
  ParticleLikelihood fast_turned(sensor, rules, floor);
  fast_turned.LinearizeAt(z_turned);
  EXPECT_NEAR(fast_turned.Fit(z_turned, turned).matched_nis, lin_cost, 1e-9);
  // A landmark behind the ray's endpoint direction (bearing pi away) is far beyond the gate.
  const std::vector<LandmarkObservation> z_behind{{7, 1.0, kPi}};
  ParticleLikelihood fast_behind(sensor, rules, floor);
  fast_behind.LinearizeAt(z_behind);
  const MeasurementFit behind = fast_behind.Fit(z_behind, x);
  EXPECT_EQ(behind.n_matched, 0);
  EXPECT_EQ(behind.n_unexpected, 1);
  EXPECT_EQ(behind.n_missed, 1);
}

TEST(FastLikelihood, RefusesAScanItWasNotLinearisedAt) {
  const Scenario& sc = test::SixCorridor();
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  ParticleLikelihood fast(world.sensor(), config.gmm.measurement, config.particle_filter.kernel);
  std::vector<LandmarkObservation> z;
  world.sensor().Observe(*sc.kidnap, &z);
  ASSERT_FALSE(z.empty());
  fast.LinearizeAt(z);
  const std::vector<LandmarkObservation> copy = z;
  EXPECT_NO_THROW(fast.Fit(z, *sc.kidnap));
  EXPECT_THROW(fast.Fit(copy, *sc.kidnap), std::exception);
}

// Near the truth (particles within a few kernel floors of it, noisy scans from it, poses near
// landmarks all over six_corridor) the linearised fit associates as the exact one and charges
// nearly the same: the approximation is of second order in the errors.
TEST(FastLikelihood, AgreesWithTheExactFitNearTheTruth) {
  const Scenario& sc = test::SixCorridor();
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const LandmarkSensor& sensor = world.sensor();
  const ParticleKernel floor = config.particle_filter.kernel;
  const ParticleLikelihood exact(sensor, config.gmm.measurement, floor);
  Rng rng(StreamKey(31, StreamPurpose::kMonteCarlo));
  int cases = 0, same_association = 0, within = 0, matched = 0;
  double worst_relative = 0.0;
  std::vector<double> relative;
  std::vector<LandmarkObservation> z;
  while (cases < 4000) {
    const Vec2 l = sensor.landmarks()[rng.UniformInt(sensor.landmarks().size())].position;
    const Pose truth(l.x() + rng.Uniform(-1.8, 1.8), l.y() + rng.Uniform(-1.8, 1.8), rng.Uniform(-kPi, kPi));
    if (!world.map().IsDiskFree(Position(truth), sc.robot_radius_m)) continue;
    sensor.ObserveNoisy(truth, rng, &z);
    if (z.empty()) continue;
    const Pose x(truth[0] + 2 * floor.sigma_m * rng.Normal(), truth[1] + 2 * floor.sigma_m * rng.Normal(),
                 WrapAngle(truth[2] + 2 * floor.sigma_rad * rng.Normal()));
    ParticleLikelihood fast(sensor, config.gmm.measurement, floor);
    fast.LinearizeAt(z);
    const MeasurementFit e = exact.Fit(z, x), f = fast.Fit(z, x);
    ++cases;
    if (e.n_matched != f.n_matched || e.n_missed != f.n_missed || e.n_unexpected != f.n_unexpected) continue;
    ++same_association;
    if (e.n_matched == 0) continue;
    ++matched;
    const double rel = std::abs(f.matched_nis - e.matched_nis) / std::max(1.0, e.matched_nis);
    relative.push_back(rel);
    worst_relative = std::max(worst_relative, rel);
    within += rel <= 0.1;
  }
  std::sort(relative.begin(), relative.end());
  std::printf("cases %d, same association %d, with pairs %d, within 10%% %d; relative difference median %.4f, "
              "99th percentile %.4f, worst %.4f\n",
              cases, same_association, matched, within, relative[relative.size() / 2],
              relative[relative.size() * 99 / 100], worst_relative);
  EXPECT_GT(matched, cases / 2);
  EXPECT_GE(same_association, cases * 995 / 1000);
  EXPECT_GE(within, matched * 99 / 100);
  EXPECT_LT(relative[relative.size() / 2], 0.02);
}

// The filter localizes with the fast likelihood as with the exact one, from the global set near
// landmarks of unique IDs (particle_filter_test's case), and its particles end elsewhere than the
// grid's (it is another likelihood, not the grid's by another name).
TEST(FastLikelihood, TheFilterConvergesGloballyWithIt) {
  const Scenario& sc = test::SixCorridor();
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const Pose truth(15.8, 18.0, 0.3);
  ASSERT_TRUE(world.map().IsDiskFree(Position(truth), sc.robot_radius_m));
  std::vector<std::vector<Pose>> poses;
  for (ParticleLikelihoodKind kind : {ParticleLikelihoodKind::kGrid, ParticleLikelihoodKind::kFast}) {
    ParticleFilterParams p = config.particle_filter;
    p.initial_particles = 100000;
    p.likelihood = kind;
    ParticleFilter pf(world.map(), world.motion(), world.sensor(), sc.robot_radius_m, p, 1);
    pf.InitializeGlobal();
    // 30 looks: past convergence, so that the kernel shrinks to its floor, where fast differs.
    int converged_at = -1;
    for (int k = 0; k < 30; ++k) {
      std::vector<LandmarkObservation> z;
      Rng rng(StreamKey(500 + k, StreamPurpose::kMonteCarlo));
      world.sensor().ObserveNoisy(truth, rng, &z);
      pf.Update(z, config.gmm.measurement);
      if (pf.Converged() && converged_at < 0) converged_at = k;
    }
    ASSERT_GE(converged_at, 0) << static_cast<int>(kind);
    EXPECT_TRUE(pf.Converged());
    const Pose mean = pf.Mean();
    EXPECT_LT((Position(mean) - Position(truth)).norm(), 0.1);
    EXPECT_LT(std::abs(WrapAngle(mean[2] - truth[2])), 0.05);
    poses.push_back(pf.poses());
  }
  EXPECT_NE(poses[0], poses[1]);
}

}  // namespace
}  // namespace m3p
