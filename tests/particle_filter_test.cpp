// The particle-filter baseline: the normal quantile and Fox's KLD bound (known answers), systematic
// resampling (expected counts), the bin clustering on constructed particle sets (heading wrap-around,
// 26-neighbourhood, full covariance), the shared measurement rules, collisions, augmented MCL's
// injection, KLD resampling, invariants (weights sum to 1), global convergence on six_corridor and
// bit-identical results across 1, 2 and 8 threads.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/statistics.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// ---- normal quantile --------------------------------------------------------------------------

// Reference values: Phi^{-1} to 17 significant digits (Wichura's AS 241, as in Python's
// statistics.NormalDist().inv_cdf).
TEST(NormalQuantileTest, KnownAnswers) {
  struct Case {
    double p, x;
  };
  const Case cases[] = {{0.5, 0.0},
                        {0.975, 1.9599639845400536},
                        {0.99, 2.3263478740408408},
                        {0.999, 3.090232306167813},
                        {0.01, -2.3263478740408408},
                        {0.9, 1.2815515655446008},
                        {0.3, -0.5244005127080407},
                        {0.02425, -1.9729610513118845},  // Acklam's region boundary
                        {1e-10, -6.361340902404056}};
  for (const Case& c : cases) EXPECT_NEAR(NormalQuantile(c.p), c.x, 1e-13 * std::max(1.0, std::abs(c.x))) << c.p;
  // The value KLD-sampling needs, against the number AMCL passes instead (pf_z = 0.99 used as z).
  EXPECT_NEAR(NormalQuantile(0.99), 2.326, 5e-4);
}

TEST(NormalQuantileTest, EdgesSymmetryAndRoundTrip) {
  EXPECT_EQ(NormalQuantile(0.0), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(NormalQuantile(1.0), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(NormalQuantile(-0.1)));
  EXPECT_TRUE(std::isnan(NormalQuantile(1.1)));
  EXPECT_TRUE(std::isnan(NormalQuantile(std::numeric_limits<double>::quiet_NaN())));
  // Symmetry where 1 - p is exact (p = 2^-k), and the round trip through the CDF everywhere.
  for (int k = 1; k <= 40; ++k) {
    const double p = std::ldexp(1.0, -k);
    EXPECT_NEAR(NormalQuantile(p), -NormalQuantile(1.0 - p), 1e-12 * std::max(1.0, -NormalQuantile(p))) << p;
  }
  for (double p = 1e-6; p < 1.0; p += 0.0137) EXPECT_NEAR(NormalCdf(NormalQuantile(p)), p, 1e-15 + 1e-13 * p) << p;
  // Deep tails keep their relative precision.
  EXPECT_NEAR(NormalCdf(NormalQuantile(1e-300)) / 1e-300, 1.0, 1e-10);
}

// ---- KLD bound ------------------------------------------------------------------------------

// n = (k-1)/(2 eps) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3, by hand with eps = 0.05 and
// z = 2.3263478740408408: k = 2: b = 2/9, 1 - b + sqrt(b) z = 1.874388..., cubed 6.585773..., times
// 1/0.1 -> 65.86 -> 66; likewise 92.21, 216.97, 1346.55, 11059.21.
TEST(KldBoundTest, HandComputedValues) {
  const double z = NormalQuantile(0.99);
  EXPECT_EQ(KldSampleBound(0, 0.05, z), 1u);
  EXPECT_EQ(KldSampleBound(1, 0.05, z), 1u);
  EXPECT_EQ(KldSampleBound(2, 0.05, z), 66u);
  EXPECT_EQ(KldSampleBound(3, 0.05, z), 93u);
  EXPECT_EQ(KldSampleBound(10, 0.05, z), 217u);
  EXPECT_EQ(KldSampleBound(100, 0.05, z), 1347u);
  EXPECT_EQ(KldSampleBound(1000, 0.05, z), 11060u);
  // Halving epsilon doubles the bound; AMCL's z = 0.99 asks for far fewer particles.
  EXPECT_EQ(KldSampleBound(100, 0.025, z), 2694u);
  EXPECT_LT(KldSampleBound(100, 0.05, 0.99), 1200u);
}

// ---- systematic resampling ------------------------------------------------------------------

std::vector<int> Counts(const std::vector<std::size_t>& picks, std::size_t n) {
  std::vector<int> c(n, 0);
  for (std::size_t i : picks) ++c[i];
  return c;
}

TEST(SystematicResampleTest, ExpectedCounts) {
  std::vector<std::size_t> picks;
  SystematicResample({0.1, 0.2, 0.3, 0.4}, 10, 0.5, &picks);
  EXPECT_EQ(Counts(picks, 4), (std::vector<int>{1, 2, 3, 4}));
  EXPECT_TRUE(std::is_sorted(picks.begin(), picks.end()));
  // Zero weights are never drawn; the comb's teeth at 1/16, 5/16, 9/16, 13/16.
  picks.clear();
  SystematicResample({0.0, 0.5, 0.0, 0.5}, 4, 0.25, &picks);
  EXPECT_EQ(picks, (std::vector<std::size_t>{1, 1, 3, 3}));
  // Unnormalised weights: the comb is laid over their total.
  picks.clear();
  SystematicResample({2.0, 6.0}, 4, 0.9, &picks);
  EXPECT_EQ(Counts(picks, 2), (std::vector<int>{1, 3}));
}

// Low variance: every particle is drawn floor(n w_i) or ceil(n w_i) times, whatever u0.
TEST(SystematicResampleTest, CountsWithinFloorAndCeil) {
  Rng rng(StreamKey(7, StreamPurpose::kMonteCarlo));
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t m = 1 + rng.UniformInt(40), n = 1 + rng.UniformInt(300);
    std::vector<double> w(m);
    double sum = 0.0;
    for (double& x : w) sum += x = rng.Uniform01() < 0.2 ? 0.0 : rng.Uniform01();
    if (sum == 0.0) w[0] = sum = 1.0;
    for (double& x : w) x /= sum;
    std::vector<std::size_t> picks;
    SystematicResample(w, n, rng.Uniform01(), &picks);
    ASSERT_EQ(picks.size(), n);
    const std::vector<int> c = Counts(picks, m);
    for (std::size_t i = 0; i < m; ++i) {
      const double expected = static_cast<double>(n) * w[i];
      EXPECT_GE(c[i], std::floor(expected - 1e-9)) << trial << " " << i;
      EXPECT_LE(c[i], std::ceil(expected + 1e-9)) << trial << " " << i;
      if (w[i] == 0.0) {
        EXPECT_EQ(c[i], 0);
      }
    }
  }
}

// ---- clustering -------------------------------------------------------------------------------

const Bounds kBox{0, 10, 0, 10};
constexpr double kBinM = 0.5, kBinRad = 0.17453292519943295;  // 10 degrees

TEST(ClusterTest, SeparateBlobsWithWeightsAndMeans) {
  PoseBinGrid grid(kBox, kBinM, kBinRad);
  std::vector<Pose> poses = {Pose(2.1, 2.1, 0.1), Pose(2.2, 2.3, 0.12), Pose(7.1, 7.2, -1.0), Pose(7.3, 7.1, -1.02)};
  std::vector<double> w = {0.1, 0.3, 0.2, 0.4};
  std::vector<int> membership;
  const std::vector<ParticleCluster> c = grid.Cluster(poses, w, &membership);
  ASSERT_EQ(c.size(), 2u);
  // Heaviest first: the blob at (7, 7) holds 0.6.
  EXPECT_NEAR(c[0].weight, 0.6, 1e-15);
  EXPECT_NEAR(c[1].weight, 0.4, 1e-15);
  EXPECT_NEAR(c[0].mean[0], (0.2 * 7.1 + 0.4 * 7.3) / 0.6, 1e-12);
  EXPECT_NEAR(c[0].mean[1], (0.2 * 7.2 + 0.4 * 7.1) / 0.6, 1e-12);
  EXPECT_NEAR(c[1].mean[0], (0.1 * 2.1 + 0.3 * 2.2) / 0.4, 1e-12);
  EXPECT_EQ(c[0].particles, 2u);
  EXPECT_EQ(membership, (std::vector<int>{1, 1, 0, 0}));
}

// Full 3x3 covariance about the weighted mean: four particles at (5 +- a, 5, 0) and (5, 5 +- b, 0)
// with equal weights give diag(a^2 / 2, b^2 / 2, 0); a heading offset correlated with x shows up
// off the diagonal.
TEST(ClusterTest, FullCovariance) {
  PoseBinGrid grid(kBox, kBinM, kBinRad);
  const double a = 0.2, b = 0.1, t = 0.05;
  const std::vector<Pose> poses = {Pose(5 + a, 5, t), Pose(5 - a, 5, -t), Pose(5, 5 + b, 0), Pose(5, 5 - b, 0)};
  const std::vector<double> w(4, 0.25);
  const std::vector<ParticleCluster> c = grid.Cluster(poses, w);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c[0].mean[0], 5.0, 1e-12);
  EXPECT_NEAR(c[0].mean[1], 5.0, 1e-12);
  EXPECT_NEAR(c[0].mean[2], 0.0, 1e-12);
  EXPECT_NEAR(c[0].cov(0, 0), a * a / 2, 1e-12);
  EXPECT_NEAR(c[0].cov(1, 1), b * b / 2, 1e-12);
  EXPECT_NEAR(c[0].cov(2, 2), t * t / 2, 1e-12);
  EXPECT_NEAR(c[0].cov(0, 2), a * t / 2, 1e-12);
  EXPECT_NEAR(c[0].cov(2, 0), a * t / 2, 1e-12);
  EXPECT_NEAR(c[0].cov(0, 1), 0.0, 1e-12);
  EXPECT_EQ(c[0].cov, c[0].cov.transpose());
}

// Headings just either side of +-pi share a cluster (the heading bins wrap around); the circular
// mean is at pi, not 0, and the heading variance is that of the wrapped deviations.
TEST(ClusterTest, HeadingWrapsAround) {
  PoseBinGrid grid(kBox, kBinM, kBinRad);
  const std::vector<Pose> poses = {Pose(5.1, 5.1, kPi - 0.03), Pose(5.2, 5.1, -kPi + 0.03)};
  const std::vector<double> w = {0.5, 0.5};
  const std::vector<ParticleCluster> c = grid.Cluster(poses, w);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(std::abs(c[0].mean[2]), kPi, 1e-12);
  EXPECT_NEAR(c[0].cov(2, 2), 0.03 * 0.03, 1e-12);
  // Without the wrap the two would sit 34 bins apart.
  EXPECT_EQ(grid.nh(), 36);
}

// 26-neighbourhood: bins that touch at a corner (x, y and heading each one bin apart) connect; one
// empty bin between two particles separates them.
TEST(ClusterTest, NeighbourhoodAndGaps) {
  PoseBinGrid grid(kBox, kBinM, kBinRad);
  const double h0 = -kPi + 0.5 * kBinRad;  // centre of heading bin 0
  const std::vector<double> w2 = {0.5, 0.5};
  EXPECT_EQ(grid.Cluster({Pose(1.25, 1.25, h0), Pose(1.75, 1.75, h0 + kBinRad)}, w2).size(), 1u);      // diagonal
  EXPECT_EQ(grid.Cluster({Pose(1.25, 1.25, h0), Pose(2.25, 1.25, h0)}, w2).size(), 2u);                // gap in x
  EXPECT_EQ(grid.Cluster({Pose(1.25, 1.25, h0), Pose(1.25, 1.25, h0 + 2 * kBinRad)}, w2).size(), 2u);  // in heading
  // A chain of touching bins is one component however long.
  std::vector<Pose> chain;
  for (int i = 0; i < 10; ++i) chain.emplace_back(1.25 + 0.5 * i, 1.25 + 0.5 * i, h0);
  EXPECT_EQ(grid.Cluster(chain, std::vector<double>(10, 0.1)).size(), 1u);
  // Particles of weight 0 are not part of the belief.
  std::vector<int> membership;
  const auto c = grid.Cluster({Pose(1.25, 1.25, h0), Pose(8.0, 8.0, 0.0)}, {1.0, 0.0}, &membership);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].particles, 1u);
  EXPECT_EQ(membership, (std::vector<int>{0, -1}));
  EXPECT_EQ(grid.CountOccupied({Pose(1.25, 1.25, h0), Pose(1.3, 1.3, h0), Pose(8, 8, 0)}), 2u);
}

// ---- the filter on six_corridor ------------------------------------------------------------

struct SixCorridorFixture {
  const Scenario& sc = test::SixCorridor();
  PlannerConfig config;
  RecoveryWorld world{sc, config, 1};
  ParticleFilter Make(ParticleFilterParams p, std::uint64_t seed = 1) const {
    return ParticleFilter(world.map(), world.motion(), world.sensor(), sc.robot_radius_m, p, seed);
  }
  std::vector<LandmarkObservation> Scan(const Pose& x, std::uint64_t stream) const {
    std::vector<LandmarkObservation> z;
    Rng rng(StreamKey(stream, StreamPurpose::kMonteCarlo));
    world.sensor().ObserveNoisy(x, rng, &z);
    return z;
  }
};

double WeightSum(const ParticleFilter& pf) {
  const std::vector<double> w = pf.Weights();
  return std::accumulate(w.begin(), w.end(), 0.0);
}

// Global initialisation, on the shifted lattice (the default) and by independent draws: every pose
// collision free for the robot disk, headings uniform, weights uniform; the lattice holds about the
// requested count (its spacing follows from the free area), the draws exactly that many.
TEST(ParticleFilterTest, GlobalInitialisationIsFreeAndUniformInHeading) {
  SixCorridorFixture f;
  for (bool lattice : {true, false}) {
    ParticleFilterParams p;
    p.initial_particles = 20000;
    p.lattice_initialization = lattice;
    ParticleFilter pf = f.Make(p);
    pf.InitializeGlobal();
    if (lattice) {
      EXPECT_NEAR(static_cast<double>(pf.size()), 20000.0, 2000.0);
    } else {
      EXPECT_EQ(pf.size(), 20000u);
    }
    const double n = static_cast<double>(pf.size());
    int headings_pos = 0;
    double mean_cos = 0.0, mean_sin = 0.0;
    for (const Pose& x : pf.poses()) {
      ASSERT_TRUE(f.world.map().IsDiskFree(Position(x), f.sc.robot_radius_m));
      ASSERT_GE(x[2], -kPi);
      ASSERT_LT(x[2], kPi);
      headings_pos += x[2] > 0;
      mean_cos += std::cos(x[2]) / n;
      mean_sin += std::sin(x[2]) / n;
    }
    EXPECT_NEAR(headings_pos / n, 0.5, 0.03) << lattice;
    EXPECT_NEAR(mean_cos, 0.0, 0.03) << lattice;
    EXPECT_NEAR(mean_sin, 0.0, 0.03) << lattice;
    EXPECT_NEAR(WeightSum(pf), 1.0, 1e-12);
  }
}

// Invariants under a run of updates with resampling, KLD and injection: weights are normalised
// (sum 1, log weights <= 0), N_eff in [1, N], the count within [min, max], headings wrapped.
TEST(ParticleFilterTest, WeightsSumToOneThroughUpdates) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.initial_particles = 20000;
  p.min_particles = 1000;
  p.max_particles = 20000;
  ParticleFilter pf = f.Make(p);
  pf.InitializeGlobal();
  Pose truth(14.5, 37.0, -1.57);  // corridor C2, facing down the corridor
  bool resampled = false;
  for (int k = 0; k < 30; ++k) {
    const Control u(k < 10 ? 0.0 : 0.3, 0.0);
    if (k >= 10) {
      Rng rng(StreamKey(100 + k, StreamPurpose::kMonteCarlo));
      truth = f.world.motion().Propagate(truth, u, f.world.motion().SampleNoise(u, rng));
      pf.Predict(u);
    }
    const ParticleUpdateStats st = pf.Update(f.Scan(truth, 200 + k), f.config.gmm.measurement);
    resampled |= st.resampled;
    EXPECT_NEAR(WeightSum(pf), 1.0, 1e-9) << k;
    EXPECT_GE(st.effective_sample_size, 1.0 - 1e-9);
    EXPECT_LE(st.effective_sample_size, static_cast<double>(st.particles_before) + 1e-6);
    EXPECT_FALSE(st.reinitialized);
    if (st.resampled) {
      EXPECT_GE(pf.size(), p.min_particles);
      EXPECT_LE(pf.size(), p.max_particles);
    }
    for (std::size_t i = 0; i < pf.size(); ++i) {
      ASSERT_LE(pf.log_weights()[i], 1e-12);
      ASSERT_GE(pf.poses()[i][2], -kPi);
      ASSERT_LT(pf.poses()[i][2], kPi);
    }
  }
  EXPECT_TRUE(resampled);
}

// A particle whose robot disk ends in an obstacle gets weight 0; the others are renormalised.
TEST(ParticleFilterTest, CollidingParticlesGetWeightZero) {
  SixCorridorFixture f;
  ParticleFilter pf = f.Make(ParticleFilterParams{});
  // Corridor C2 (x 13-16) at y = 34: one particle heading into the west wall at x = 13 from 0.47 m
  // (the robot radius is 0.46 m), one heading along the corridor.
  pf.SetParticles({Pose(13.47, 34.0, kPi), Pose(14.5, 34.0, kPi / 2)}, {std::log(0.5), std::log(0.5)});
  pf.Predict(Control(0.5, 0.0));
  EXPECT_EQ(pf.log_weights()[0], kNegInf);
  EXPECT_NEAR(pf.log_weights()[1], 0.0, 1e-15);
  EXPECT_EQ(pf.Clusters().size(), 1u);
}

// Augmented MCL's w_avg uses the same likelihood as the weights, collision evidence included (issue
// 20): a motion update that rules out half the mass halves the predictive likelihood the averages see.
TEST(ParticleFilterTest, AugmentedMclCountsTheCollisionEvidence) {
  SixCorridorFixture f;
  ParticleFilter pf = f.Make(ParticleFilterParams{});
  pf.SetParticles({Pose(13.47, 34.0, kPi), Pose(14.5, 34.0, kPi / 2)}, {std::log(0.5), std::log(0.5)});
  pf.Predict(Control(0.5, 0.0));  // the first particle drives into the west wall
  const std::vector<LandmarkObservation> z = f.Scan(pf.poses()[1], 7);
  const ParticleUpdateStats st = pf.Update(z, f.config.gmm.measurement);
  EXPECT_NEAR(st.log_motion_evidence, std::log(0.5), 1e-12);
  // The first update starts both averages at w_avg = (surviving mass) 2^{n_z} sum_i w_i p(z | x_i).
  const double w_avg = std::exp(st.log_motion_evidence + st.log_predictive_likelihood +
                                static_cast<double>(z.size()) * std::log(2.0));
  EXPECT_NEAR(st.w_slow, w_avg, 1e-12 * w_avg);
  EXPECT_NEAR(st.w_fast, w_avg, 1e-12 * w_avg);
  // Nothing ruled out since: the next update's motion evidence is 1.
  pf.Predict(Control(0.0, 0.1));
  const ParticleUpdateStats next = pf.Update(f.Scan(pf.poses()[0], 8), f.config.gmm.measurement);
  EXPECT_EQ(next.log_motion_evidence, 0.0);
}

// The particle likelihood follows the mixture's rules: for a hypothesis with the kernel's covariance
// it computes the same pair costs (S = R + H K H^T at the prior, exact innovations), so it finds the
// same associations and charges the same unexplained measurements as the EKF fit; its NIS is the sum
// of the pairs', which for a small kernel is close to the EKF's (sequential, correlated) one.
TEST(ParticleFilterTest, LikelihoodSharesTheMixtureRules) {
  SixCorridorFixture f;
  const MeasurementUpdateParams& rules = f.config.gmm.measurement;
  const ParticleKernel kernel{0.02, 0.01};
  const ParticleLikelihood likelihood(f.world.sensor(), rules, kernel);
  Rng rng(StreamKey(5, StreamPurpose::kMonteCarlo));
  int compared = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Pose truth(rng.Uniform(1, 29), rng.Uniform(1, 37), rng.Uniform(-kPi, kPi));
    if (!f.world.map().IsDiskFree(Position(truth), f.sc.robot_radius_m)) continue;
    const Pose x(truth[0] + 0.02 * rng.Normal(), truth[1] + 0.02 * rng.Normal(),
                 WrapAngle(truth[2] + 0.01 * rng.Normal()));
    const std::vector<LandmarkObservation> z = f.Scan(truth, 1000 + trial);
    const MeasurementFit pf_fit = likelihood.Fit(z, x);
    Gaussian g;
    g.mean = x;
    g.cov = Mat3::Zero();
    g.cov.diagonal() << kernel.sigma_m * kernel.sigma_m, kernel.sigma_m * kernel.sigma_m,
        kernel.sigma_rad * kernel.sigma_rad;
    const MeasurementFit ekf_fit = UpdateWithObservations(f.world.sensor(), z, rules, &g, false);
    EXPECT_EQ(pf_fit.n_observed, ekf_fit.n_observed);
    EXPECT_EQ(pf_fit.n_matched, ekf_fit.n_matched);
    EXPECT_EQ(pf_fit.n_predicted, ekf_fit.n_predicted);
    EXPECT_EQ(pf_fit.n_unexpected, ekf_fit.n_unexpected);
    EXPECT_EQ(pf_fit.n_missed, ekf_fit.n_missed);
    EXPECT_NEAR(pf_fit.mahalanobis_sq - pf_fit.matched_nis, ekf_fit.mahalanobis_sq - ekf_fit.matched_nis, 1e-12);
    // The summed pair costs ignore the kernel's correlation across landmarks: within a factor of 3.
    if (ekf_fit.matched_nis > 1.0) {
      EXPECT_GT(pf_fit.matched_nis, ekf_fit.matched_nis / 3.0);
      EXPECT_LT(pf_fit.matched_nis, ekf_fit.matched_nis * 3.0);
    }
    compared += pf_fit.n_matched > 1;
  }
  EXPECT_GT(compared, 50);
  // The point particle: no kernel, margins at their minimum, NIS with S = R exactly.
  const ParticleLikelihood point(f.world.sensor(), rules, ParticleKernel{});
  EXPECT_DOUBLE_EQ(point.margins().position_m, rules.margin_min_m);
  EXPECT_DOUBLE_EQ(point.margins().heading_rad, rules.margin_min_rad);
  const Pose k = *f.sc.kidnap;
  const std::vector<LandmarkObservation> z = f.Scan(k, 77);
  double nis = 0.0;
  for (const LandmarkObservation& o : z) {
    int landmark = -1;
    for (std::size_t i = 0; i < f.world.sensor().landmarks().size(); ++i)
      if (f.world.sensor().IsVisible(k, static_cast<int>(i)) && f.world.sensor().landmarks()[i].id == o.id)
        landmark = static_cast<int>(i);
    ASSERT_GE(landmark, 0);
    const Vec2 h = LandmarkSensor::Measure(k, f.world.sensor().landmarks()[landmark].position);
    const Mat2 r = f.world.sensor().NoiseCovariance(h[0]);
    const double er = o.range_m - h[0], eb = WrapAngle(o.bearing_rad - h[1]);
    nis += er * er / r(0, 0) + eb * eb / r(1, 1);
  }
  const MeasurementFit fit = point.Fit(z, k);
  EXPECT_EQ(fit.n_matched, static_cast<int>(z.size()));
  EXPECT_NEAR(fit.mahalanobis_sq, nis, 1e-9 * nis);
}

// KLD-sampling: a set packed into few bins shrinks to the lower clamp; the count after resampling
// is the clamped bound of the occupied bins of the new set.
TEST(ParticleFilterTest, KldResamplingAdaptsTheCount) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.initial_particles = p.max_particles = 40000;
  p.min_particles = 300;
  p.roughen = false;
  ParticleFilter pf = f.Make(p);
  pf.InitializeGlobal();
  // Uniform over the free space: tens of thousands of occupied bins, so the bound exceeds the clamp.
  EXPECT_EQ(pf.Resample(), 40000u);
  // All particles within one bin's worth of one pose: k of a few bins, n = min.
  std::vector<Pose> tight(5000, Pose(14.3, 34.3, 1.5));
  for (std::size_t i = 0; i < tight.size(); ++i) tight[i][0] += 0.1 * static_cast<double>(i % 3);
  pf.SetParticles(tight, std::vector<double>(tight.size(), 0.0));
  EXPECT_EQ(pf.Resample(), 300u);
  // Six tight clouds (the corridor hypotheses of the kidnap pose), 4 bins each: 24 bins.
  std::vector<Pose> six;
  const double xs[6] = {6.5, 14.5, 22.5, 7.5, 15.5, 23.5};
  for (int c = 0; c < 6; ++c)
    for (int j = 0; j < 1000; ++j)
      six.emplace_back(xs[c] + 0.25 + 0.5 * (j % 2), c < 3 ? 34.25 + 0.5 * (j / 2 % 2) : 3.25, 0.05);
  pf.SetParticles(six, std::vector<double>(six.size(), 0.0));
  p.min_particles = 1;
  ParticleFilter small = f.Make(p);
  small.SetParticles(six, std::vector<double>(six.size(), 0.0));
  const std::size_t k = 6 * 2 + 3 * 2;  // the top clouds span 2 x 2 bins, the bottom ones 2 x 1
  const std::size_t bound = KldSampleBound(k, p.kld_epsilon, NormalQuantile(p.kld_confidence));
  // The unclamped bound of the current set (what the records' kld_bound_history holds) is the same
  // n(k) = 335; under the default budget's clamp (3000) the count stays at the clamp, as it does in the
  // six-corridor episodes once Algorithm 1's look-alike corridors are all that is left.
  EXPECT_EQ(pf.KldBound(pf.Clusters()), bound);
  EXPECT_EQ(bound, 335u);
  EXPECT_LT(bound, ParticleFilterParams{}.min_particles);
  // A cloud whose weight is zero occupies no bin.
  std::vector<double> logw(six.size(), 0.0);
  for (std::size_t i = 5000; i < six.size(); ++i) logw[i] = -std::numeric_limits<double>::infinity();
  pf.SetParticles(six, logw);
  EXPECT_EQ(pf.KldBound(pf.Clusters()), KldSampleBound(k - 2, p.kld_epsilon, NormalQuantile(p.kld_confidence)));
  EXPECT_EQ(small.Resample(), bound);
  // particles_per_hypothesis: the same six clouds (six hypotheses, each 1/6 of the weight) keep 400
  // particles each whatever Fox's bound says; with one cloud left, 400 (above the bound of its bins).
  p.particles_per_hypothesis = 400;
  ParticleFilter dense = f.Make(p);
  dense.SetParticles(six, std::vector<double>(six.size(), 0.0));
  EXPECT_EQ(dense.Resample(), 2400u);
  dense.SetParticles(six, logw);  // five clouds of weight
  EXPECT_EQ(dense.Resample(), 2000u);
  std::vector<double> one(six.size(), -std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < 1000; ++i) one[i] = 0.0;
  dense.SetParticles(six, one);
  EXPECT_EQ(dense.Resample(), 400u);
  // A cloud below min_cluster_weight is not a hypothesis: it asks for nothing.
  std::vector<double> light(six.size(), 0.0);
  for (std::size_t i = 1000; i < 2000; ++i) light[i] = std::log(1e-5);
  dense.SetParticles(six, light);
  EXPECT_EQ(dense.Resample(), 2000u);
}

// Augmented MCL: a filter that has converged on the robot and then sees what it cannot explain (the
// robot was carried elsewhere) lets w_fast fall below w_slow and injects global samples.
TEST(ParticleFilterTest, AugmentedMclInjectsAfterAKidnapping) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.min_particles = 2000;
  p.max_particles = 2000;
  ParticleFilter pf = f.Make(p);
  const Pose here(16.5, 18.2, 0.0);  // beside the unique landmarks L1
  std::vector<Pose> cloud;
  Rng rng(StreamKey(9, StreamPurpose::kMonteCarlo));
  for (int i = 0; i < 2000; ++i)
    cloud.emplace_back(here[0] + 0.05 * rng.Normal(), here[1] + 0.05 * rng.Normal(), 0.02 * rng.Normal());
  pf.SetParticles(cloud, std::vector<double>(cloud.size(), 0.0));
  for (int k = 0; k < 30; ++k) {
    const ParticleUpdateStats st = pf.Update(f.Scan(here, 300 + k), f.config.gmm.measurement);
    EXPECT_EQ(st.injected, 0u) << k;
  }
  // Kidnapped into corridor C2: nothing of what it sees there matches the landmarks around L1.
  // w_fast (alpha 0.1) falls by about 10% per step, w_slow hardly moves; once the ratio is below
  // 1 - min_injection_fraction, global samples are injected.
  std::size_t injected = 0;
  int first_injection = -1;
  for (int k = 0; k < 60; ++k) {
    const ParticleUpdateStats st = pf.Update(f.Scan(*f.sc.kidnap, 400 + k), f.config.gmm.measurement);
    if (st.injected > 0 && first_injection < 0) first_injection = k;
    injected += st.injected;
  }
  EXPECT_GE(first_injection, 5);
  EXPECT_LT(first_injection, 40);
  EXPECT_GT(injected, 1000u);
}

// Global localization: the robot stands beside the unique landmarks L1 (and its pillar); the filter,
// initialised over the whole free space, converges on the true pose within a few observations.
TEST(ParticleFilterTest, ConvergesGloballyNearUniqueLandmarks) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.initial_particles = 100000;
  ParticleFilter pf = f.Make(p);
  pf.InitializeGlobal();
  const Pose truth(15.8, 18.0, 0.3);
  ASSERT_TRUE(f.world.map().IsDiskFree(Position(truth), f.sc.robot_radius_m));
  int converged_at = -1;
  for (int k = 0; k < 15 && converged_at < 0; ++k) {
    pf.Update(f.Scan(truth, 500 + k), f.config.gmm.measurement);
    if (pf.Converged()) converged_at = k;
  }
  ASSERT_GE(converged_at, 0);
  const Pose mean = pf.Mean();
  EXPECT_LT((Position(mean) - Position(truth)).norm(), 0.1);
  EXPECT_LT(std::abs(WrapAngle(mean[2] - truth[2])), 0.05);
  const std::vector<ParticleCluster> c = pf.Clusters();
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c[0].weight, 1.0, 1e-9);
}

TEST(ParticleFilterTest, ConvergedTestOnConstructedSets) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.converged_radius_m = 0.5;
  p.converged_heading_rad = 0.2;
  ParticleFilter pf = f.Make(p);
  const std::vector<double> w4(4, 0.0);
  pf.SetParticles({Pose(5, 5, 0), Pose(5.4, 5, 0), Pose(5, 5.4, 0.1), Pose(5.2, 5.2, -0.1)}, w4);
  EXPECT_TRUE(pf.Converged());
  pf.SetParticles({Pose(5, 5, 0), Pose(5.4, 5, 0), Pose(5, 5.4, 0.1), Pose(6.2, 5.2, -0.1)}, w4);
  EXPECT_FALSE(pf.Converged());  // one particle 0.9 m from the mean
  pf.SetParticles({Pose(5, 5, 0), Pose(5.1, 5, 0), Pose(5, 5.1, 0.5), Pose(5.1, 5.1, -0.1)}, w4);
  EXPECT_FALSE(pf.Converged());  // heading spread
  pf.SetParticles({Pose(5, 5, kPi - 0.05), Pose(5.1, 5, -kPi + 0.05), Pose(5, 5.1, kPi), Pose(5.1, 5.1, -kPi)}, w4);
  EXPECT_TRUE(pf.Converged());  // across the wrap
  pf.SetParticles({Pose(5, 5, 0), Pose(5.1, 5, 0), Pose(5, 5.1, 0), Pose(25, 25, 0)}, {0.0, 0.0, 0.0, kNegInf});
  EXPECT_TRUE(pf.Converged());  // the far particle has weight 0
  // A far cluster below min_cluster_weight (1%) is not a hypothesis; above it, it is.
  const double light = std::log(0.005 / 0.995 * 3.0), heavy = std::log(0.05 / 0.95 * 3.0);
  pf.SetParticles({Pose(5, 5, 0), Pose(5.1, 5, 0), Pose(5, 5.1, 0), Pose(25, 25, 0)}, {0.0, 0.0, 0.0, light});
  EXPECT_TRUE(pf.Converged());
  pf.SetParticles({Pose(5, 5, 0), Pose(5.1, 5, 0), Pose(5, 5.1, 0), Pose(25, 25, 0)}, {0.0, 0.0, 0.0, heavy});
  EXPECT_FALSE(pf.Converged());
}

// Same seed, same calls: bit-identical particles and weights with the serial executor and with 1, 2
// and 8 TBB threads (blocks of fixed size, block-keyed streams, block-ordered reductions).
TEST(ParticleFilterTest, BitIdenticalAcrossThreadCounts) {
  SixCorridorFixture f;
  ParticleFilterParams p;
  p.initial_particles = 30000;
  p.min_particles = 3000;
  p.max_particles = 30000;
  auto run = [&](const Executor& ex) {
    ParticleFilter pf = f.Make(p, 42);
    pf.InitializeGlobal(ex);
    Pose truth(14.5, 37.0, -1.57);
    for (int k = 0; k < 25; ++k) {
      const Control u(k < 5 ? 0.0 : 0.4, k < 15 ? 0.0 : 0.2);
      if (k >= 5) {
        Rng rng(StreamKey(600 + k, StreamPurpose::kMonteCarlo));
        truth = f.world.motion().Propagate(truth, u, f.world.motion().SampleNoise(u, rng));
        pf.Predict(u, ex);
      }
      pf.Update(f.Scan(truth, 700 + k), f.config.gmm.measurement, ex);
    }
    return std::make_pair(pf.poses(), pf.log_weights());
  };
  const auto reference = run(Serial());
  ASSERT_GT(reference.first.size(), 0u);
  for (int threads : {1, 2, 8}) {
    const TbbExecutor ex(threads);
    const auto other = run(ex);
    ASSERT_EQ(other.first.size(), reference.first.size()) << threads;
    for (std::size_t i = 0; i < reference.first.size(); ++i) {
      ASSERT_EQ(other.first[i], reference.first[i]) << threads << " " << i;
      ASSERT_EQ(other.second[i], reference.second[i]) << threads << " " << i;
    }
  }
}

TEST(ParticleFilterTest, RejectsBadParameters) {
  SixCorridorFixture f;
  auto bad = [&](auto mutate) {
    ParticleFilterParams p;
    mutate(p);
    EXPECT_THROW(f.Make(p), InputError);
  };
  bad([](ParticleFilterParams& p) { p.initial_particles = 0; });
  bad([](ParticleFilterParams& p) { p.max_particles = p.min_particles - 1; });
  bad([](ParticleFilterParams& p) { p.resample_ess_fraction = 0.0; });
  bad([](ParticleFilterParams& p) { p.kld_epsilon = -1.0; });
  bad([](ParticleFilterParams& p) { p.kld_confidence = 1.0; });
  bad([](ParticleFilterParams& p) { p.bin_size_m = 0.0; });
  bad([](ParticleFilterParams& p) { p.alpha_fast = 2.0; });
  bad([](ParticleFilterParams& p) { p.kernel.sigma_m = std::nan(""); });
  bad([](ParticleFilterParams& p) { p.block_size = 0; });
}

}  // namespace
