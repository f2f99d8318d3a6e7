// Gaussian-mixture belief: eq. 2 weight update, Algorithm 2's duration factor, pruning, merging by
// moment matching, impossible modes, invariants under random updates and executor determinism.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::Obs;
using test::SensorWithRange;

Mode MakeMode(const Pose& mean, double weight, const Mat3& cov = Mat3::Identity() * 1e-4, int label = 0) {
  Mode m;
  m.g.mean = mean;
  m.g.cov = cov;
  m.weight = weight;
  m.label = label;
  return m;
}

// Eq. 2: w_i <- w_i exp(-D_i^2 / 2) / sum, with D_i^2 the innovation Mahalanobis distance of each mode.
TEST(GaussianMixtureTest, UpdateImplementsEq2) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  const LandmarkSensor sensor({{5, Vec2(4, 5)}, {5, Vec2(14, 5)}}, SensorWithRange(2.0), map);
  Mat3 pa = Mat3::Zero(), pb = Mat3::Zero();
  pa.diagonal() << 0.01, 0.01, 0.005;
  pb.diagonal() << 0.02, 0.015, 0.004;
  GaussianMixture gmm({MakeMode(Pose(3, 5, 0), 0.3, pa, 0), MakeMode(Pose(13.1, 5.05, 0.02), 0.7, pb, 1)});
  const LandmarkObservation z{5, 1.02, 0.01};
  // D^2 by hand for each mode: nu^T (H P H^T + R)^-1 nu.
  const auto d2 = [&](const Pose& mu, const Mat3& p, const Vec2& l) {
    const Vec2 h = LandmarkSensor::Measure(mu, l);
    const Mat23 hj = LandmarkSensor::Jacobian(mu, l);
    const Mat2 s = hj * p * hj.transpose() + sensor.NoiseCovariance(h[0]);
    const Vec2 nu(z.range_m - h[0], WrapAngle(z.bearing_rad - h[1]));
    return nu.dot(s.inverse() * nu);
  };
  const double da = d2(Pose(3, 5, 0), pa, Vec2(4, 5)), db = d2(Pose(13.1, 5.05, 0.02), pb, Vec2(14, 5));
  ASSERT_GT(std::abs(da - db), 0.1);  // the two modes fit differently
  const double ua = 0.3 * std::exp(-0.5 * da), ub = 0.7 * std::exp(-0.5 * db);
  GmmParams params;
  const GmmUpdateStats st = gmm.Update(sensor, {z}, params, 0.1);
  ASSERT_EQ(gmm.size(), 2u);
  EXPECT_EQ(st.modes_before, 2);
  EXPECT_EQ(st.modes_after, 2);
  EXPECT_NEAR(gmm[0].weight, ua / (ua + ub), 1e-12);
  EXPECT_NEAR(gmm[1].weight, ub / (ua + ub), 1e-12);
  EXPECT_EQ(gmm[0].beta, 0.0);  // both modes agree with the observation counts: no gamma
  EXPECT_EQ(gmm[1].beta, 0.0);

  // A missed certain landmark contributes unmatched_mahalanobis_sq to D^2 (gamma switched off).
  GaussianMixture miss({MakeMode(Pose(3, 5, 0), 0.4, pa, 0), MakeMode(Pose(9, 5, 0), 0.6, pa, 1)});
  params.gamma_rate = 0.0;
  params.measurement.unmatched_mahalanobis_sq = 2.0;
  miss.Update(sensor, {}, params, 0.1);
  const double va = 0.4 * std::exp(-1.0), vb = 0.6;
  ASSERT_EQ(miss.size(), 2u);
  EXPECT_NEAR(miss[0].weight, va / (va + vb), 1e-12);
  EXPECT_NEAR(miss[1].weight, vb / (va + vb), 1e-12);
}

// World for Algorithm 2: mode A at (2, 5) sees only ID 1; mode B at (12, 5) sees IDs 2, 3 and 4.
struct Alg2Fixture {
  CollisionMap map{World{Bounds{0, 20, 0, 10}, {}}};
  LandmarkSensor sensor{
      {{1, Vec2(3, 5)}, {2, Vec2(13, 5)}, {3, Vec2(13, 6)}, {4, Vec2(13, 4)}}, SensorWithRange(2.0), map};
  Pose a{2, 5, 0}, b{12, 5, 0};
  GmmParams Params() const {
    GmmParams p;
    p.gamma_rate = 1.0;                          // large c to make gamma visible
    p.measurement.unmatched_mahalanobis_sq = 0;  // isolate gamma from the D^2 penalty
    p.delta_w = 1e-12;
    return p;
  }
};

// Algorithm 2: a mismatching mode has beta += dt and weight *= exp(-c alpha beta); an agreeing mode has
// beta -= 1 floored at 0 and no penalty. Mode B predicts 3 and matches none of 1 observation: alpha = 4.
TEST(GaussianMixtureTest, Algorithm2DurationFactor) {
  const Alg2Fixture f;
  Mode ma = MakeMode(f.a, 0.5, Mat3::Identity() * 1e-4, 0);
  ma.beta = 2.5;
  GaussianMixture gmm({ma, MakeMode(f.b, 0.5, Mat3::Identity() * 1e-4, 1)});
  const std::vector<LandmarkObservation> z{Obs(1, f.a, Vec2(3, 5))};
  const double dt = 0.5;
  const double expected_beta_a[3] = {1.5, 0.5, 0.0};
  const double expected_beta_b[3] = {0.5, 1.0, 1.5};
  double log_ratio = 0.0;  // log(w_B / w_A)
  for (int step = 0; step < 3; ++step) {
    gmm.Update(f.sensor, z, f.Params(), dt);
    ASSERT_EQ(gmm.size(), 2u);
    log_ratio += -1.0 * 4 * expected_beta_b[step];
    EXPECT_DOUBLE_EQ(gmm[0].beta, expected_beta_a[step]) << step;
    EXPECT_DOUBLE_EQ(gmm[1].beta, expected_beta_b[step]) << step;
    EXPECT_NEAR(std::log(gmm[1].weight / gmm[0].weight), log_ratio, 1e-9) << step;
    EXPECT_NEAR(gmm[0].weight + gmm[1].weight, 1.0, 1e-12);
  }
}

// Algorithm 2's alpha = max(1 + n_z - n_zh, 1 + n_h - n_zh): with one observation of B's ID 2,
// A has alpha 2 (n_z = n_h = 1, n_zh = 0) and B has alpha 3 (n_h = 3, n_zh = 1).
TEST(GaussianMixtureTest, Algorithm2AlphaFromCounts) {
  const Alg2Fixture f;
  GaussianMixture gmm({MakeMode(f.a, 0.5, Mat3::Identity() * 1e-4, 0), MakeMode(f.b, 0.5, Mat3::Identity() * 1e-4, 1)});
  gmm.Update(f.sensor, {Obs(2, f.b, Vec2(13, 5))}, f.Params(), 0.5);
  ASSERT_EQ(gmm.size(), 2u);
  EXPECT_DOUBLE_EQ(gmm[0].beta, 0.5);
  EXPECT_DOUBLE_EQ(gmm[1].beta, 0.5);
  const double wa = std::exp(-1.0 * 2 * 0.5), wb = std::exp(-1.0 * 3 * 0.5);
  EXPECT_NEAR(gmm[0].weight, wa / (wa + wb), 1e-12);
  EXPECT_NEAR(gmm[1].weight, wb / (wa + wb), 1e-12);
  // More observations than predictions: B sees its three plus A's ID 1 -> n_z = 4, n_h = n_zh = 3, alpha 2.
  GaussianMixture only_b(
      {MakeMode(f.b, 0.5, Mat3::Identity() * 1e-4, 1), MakeMode(Pose(8, 8, 0), 0.5, Mat3::Identity() * 1e-4, 2)});
  const std::vector<LandmarkObservation> z{Obs(2, f.b, Vec2(13, 5)), Obs(3, f.b, Vec2(13, 6)), Obs(4, f.b, Vec2(13, 4)),
                                           LandmarkObservation{1, 1.0, kPi}};
  only_b.Update(f.sensor, z, f.Params(), 0.5);
  ASSERT_EQ(only_b.size(), 2u);
  // The mode at (8, 8) predicts nothing and sees 4: alpha = max(1 + 4, 1) = 5.
  const double w1 = std::exp(-2 * 0.5), w2 = std::exp(-5 * 0.5);
  EXPECT_NEAR(only_b[0].weight, w1 / (w1 + w2), 1e-12);
  EXPECT_NEAR(only_b[1].weight, w2 / (w1 + w2), 1e-12);
}

// Prune removes modes below the threshold, renormalises, and never removes the heaviest.
TEST(GaussianMixtureTest, Prune) {
  GaussianMixture gmm({MakeMode(Pose(0, 0, 0), 0.5), MakeMode(Pose(1, 0, 0), 0.3), MakeMode(Pose(2, 0, 0), 0.195),
                       MakeMode(Pose(3, 0, 0), 0.005)});
  EXPECT_EQ(gmm.Prune(0.01), 1);
  ASSERT_EQ(gmm.size(), 3u);
  EXPECT_NEAR(gmm[0].weight, 0.5 / 0.995, 1e-15);
  EXPECT_NEAR(gmm[1].weight, 0.3 / 0.995, 1e-15);
  EXPECT_NEAR(gmm[2].weight, 0.195 / 0.995, 1e-15);
  EXPECT_EQ(gmm[2].g.mean.x(), 2.0);
  // Every mode below the threshold: the heaviest survives alone.
  GaussianMixture all({MakeMode(Pose(0, 0, 0), 0.2), MakeMode(Pose(1, 0, 0), 0.45), MakeMode(Pose(2, 0, 0), 0.35)});
  EXPECT_EQ(all.Prune(0.9), 2);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].g.mean.x(), 1.0);
  EXPECT_DOUBLE_EQ(all[0].weight, 1.0);
  // Equal weights: the lowest index is the heaviest.
  GaussianMixture tie({MakeMode(Pose(0, 0, 0), 0.5), MakeMode(Pose(1, 0, 0), 0.5)});
  EXPECT_EQ(tie.MostLikely(), 0u);
  EXPECT_EQ(tie.Prune(0.9), 1);
  EXPECT_EQ(tie[0].g.mean.x(), 0.0);
  // A single mode is never pruned.
  GaussianMixture one({MakeMode(Pose(0, 0, 0), 1.0)});
  EXPECT_EQ(one.Prune(2.0), 0);
  EXPECT_EQ(one.size(), 1u);
}

// The negligible-contribution rule: thousands of equally likely modes are all kept (the paper's rule keeps
// one of them); clearly lighter modes go, lightest first, only while their total stays within the budget.
TEST(GaussianMixtureTest, PruneNegligible) {
  std::vector<Mode> equal;
  for (int i = 0; i < 4000; ++i) equal.push_back(MakeMode(Pose(0.01 * i, 0, 0), 1.0));
  GaussianMixture all(equal);
  EXPECT_EQ(all.PruneNegligible(0.01, 0.01, 0.01), 0);
  EXPECT_EQ(all.size(), 4000u);
  GaussianMixture paper(equal);
  EXPECT_EQ(paper.Prune(0.01), 3999);  // the paper's rule: one survivor the data did not single out
  // 0.5, 0.3, 0.195 and three light ones (0.002, 0.002, 0.001): all three go (total 0.005 <= 0.01).
  GaussianMixture gmm({MakeMode(Pose(0, 0, 0), 0.5), MakeMode(Pose(1, 0, 0), 0.3), MakeMode(Pose(2, 0, 0), 0.195),
                       MakeMode(Pose(3, 0, 0), 0.002), MakeMode(Pose(4, 0, 0), 0.002), MakeMode(Pose(5, 0, 0), 0.001)});
  double removed = 0.0;
  EXPECT_EQ(gmm.PruneNegligible(0.01, 0.01, 0.01, &removed), 3);
  EXPECT_NEAR(removed, 0.005, 1e-15);
  ASSERT_EQ(gmm.size(), 3u);
  EXPECT_NEAR(gmm[2].weight, 0.195 / 0.995, 1e-15);
  // A budget of 0.0035: the lightest (0.001) and then one of the 0.002s (the higher index first) fit.
  GaussianMixture tight({MakeMode(Pose(0, 0, 0), 0.5), MakeMode(Pose(1, 0, 0), 0.495), MakeMode(Pose(3, 0, 0), 0.002),
                         MakeMode(Pose(4, 0, 0), 0.002), MakeMode(Pose(5, 0, 0), 0.001)});
  EXPECT_EQ(tight.PruneNegligible(0.01, 0.01, 0.0035), 2);
  ASSERT_EQ(tight.size(), 3u);
  EXPECT_EQ(tight[2].g.mean.x(), 3.0);
  // Relative: 0.004 is below delta_w but not below 1% of the heaviest (0.396 x 0.01 = 0.00396): kept.
  GaussianMixture rel({MakeMode(Pose(0, 0, 0), 0.3), MakeMode(Pose(1, 0, 0), 0.3), MakeMode(Pose(2, 0, 0), 0.396),
                       MakeMode(Pose(3, 0, 0), 0.004)});
  EXPECT_EQ(rel.PruneNegligible(0.01, 0.01, 0.01), 0);
  EXPECT_EQ(rel.size(), 4u);
}

// kUnexplained: a light mode that has explained every measurement stays, however light (its weight
// against a look-alike is where its sample fell, not evidence); once it has failed to explain one, the
// negligible rule applies to it, as it does to a mode below prune_strong_relative x the heaviest. The
// update counts the failures: an unexpected observation or a missed certain landmark.
TEST(GaussianMixtureTest, PruneUnexplainedKeepsModesThatExplainEverything) {
  GaussianMixture gmm({MakeMode(Pose(0, 0, 0), 0.995, Mat3::Identity() * 1e-4, 0),
                       MakeMode(Pose(5, 0, 0), 0.005, Mat3::Identity() * 1e-4, 1)});
  GmmParams unexplained;
  unexplained.prune_rule = PruneRule::kUnexplained;
  GmmParams negligible;
  negligible.prune_rule = PruneRule::kNegligible;
  GaussianMixture a = gmm, b = gmm;
  EXPECT_EQ(a.PruneWith(unexplained), 0);
  EXPECT_EQ(a.size(), 2u);
  EXPECT_EQ(b.PruneWith(negligible), 1);
  gmm.mutable_modes()[1].unexplained = 1;
  EXPECT_EQ(gmm.PruneWith(unexplained), 1);
  ASSERT_EQ(gmm.size(), 1u);
  EXPECT_EQ(gmm[0].label, 0);
  GaussianMixture overwhelming({MakeMode(Pose(0, 0, 0), 1.0, Mat3::Identity() * 1e-4, 0),
                                MakeMode(Pose(5, 0, 0), 1e-13, Mat3::Identity() * 1e-4, 1)});
  EXPECT_EQ(overwhelming.PruneWith(unexplained), 1);  // below 1e-12 x the heaviest

  // The counts: landmark 5 at (4, 5), range 2. Mode 0 sees it where it is observed; mode 1 is too far
  // away to see it (an unexpected observation); mode 2 sees it 0.5 m off in range (outside the
  // association gate: an unexpected observation and a missed landmark).
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  const LandmarkSensor sensor({{5, Vec2(4, 5)}}, SensorWithRange(2.0), map);
  GaussianMixture three({MakeMode(Pose(3, 5, 0), 0.4, Mat3::Identity() * 1e-4, 0),
                         MakeMode(Pose(15, 5, 0), 0.3, Mat3::Identity() * 1e-4, 1),
                         MakeMode(Pose(2.5, 5, 0), 0.3, Mat3::Identity() * 1e-4, 2)});
  GmmParams keep_all = unexplained;
  keep_all.delta_w = 0.0;  // count, do not prune
  three.Update(sensor, {LandmarkObservation{5, 1.0, 0.0}}, keep_all, 0.1);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[0].unexplained, 0);
  EXPECT_EQ(three[1].unexplained, 1);
  EXPECT_EQ(three[2].unexplained, 1);
}

// Algorithm 1's relative prune (issue 23): with prune_rule unexplained, a mode that explained every
// observation goes only below explained_relative_delta_w x the heaviest; an unexplained one below
// relative_delta_w. Landmarks of ID 5 at (4, 5) and (14, 5), range 2: mode A at (3, 5, 0) fits the
// observation (1 m, 0 rad) exactly, mode B, the look-alike, fits it with D^2 in [10, 18] (associated,
// explained, weight ratio between 1e-4 and 1%), mode C at (10, 5, 0) sees nothing (unexpected).
TEST(GaussianMixtureTest, RelativePruneSparesModesThatExplainEverything) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  const LandmarkSensor sensor({{5, Vec2(4, 5)}, {5, Vec2(14, 5)}}, SensorWithRange(2.0), map);
  const Mat3 p = Mat3::Identity() * 1e-4;
  const LandmarkObservation z{5, 1.0, 0.0};
  const auto d2 = [&](const Pose& mu) {
    return InnovationMahalanobisSq(sensor, Vec2(14, 5), Vec2(z.range_m, z.bearing_rad), Gaussian{mu, p});
  };
  double offset = 0.0;
  for (double o = 0.005; o < 0.5 && offset == 0.0; o += 0.005) {
    const double d = d2(Pose(13.0 - o, 5, 0));
    if (d >= 10.0 && d <= 18.0) offset = o;
  }
  ASSERT_GT(offset, 0.0);
  const GaussianMixture start({MakeMode(Pose(3, 5, 0), 1.0, p, 0), MakeMode(Pose(13.0 - offset, 5, 0), 1.0, p, 1),
                               MakeMode(Pose(10, 5, 0), 1.0, p, 2)});
  GmmParams params;
  params.prune_rule = PruneRule::kUnexplained;
  GaussianMixture spared = start, alike = start, negligible = start;
  spared.UpdateRelative(sensor, {z}, params, 0.1, 0.01, 1e-6);
  ASSERT_EQ(spared.size(), 2u);  // C went (unexplained, below 1%); B stays (explained, above 1e-6)
  EXPECT_EQ(spared[0].label, 0);
  EXPECT_EQ(spared[1].label, 1);
  EXPECT_LT(spared[1].weight, 0.01 * spared[0].weight);
  EXPECT_GT(spared[1].weight, 1e-4 * spared[0].weight);
  EXPECT_NEAR(spared[0].weight + spared[1].weight, 1.0, 1e-12);
  // The rule before (explained_relative_delta_w = relative_delta_w): both go.
  alike.UpdateRelative(sensor, {z}, params, 0.1, 0.01, 0.01);
  ASSERT_EQ(alike.size(), 1u);
  EXPECT_EQ(alike[0].label, 0);
  // Another prune rule ignores the explained threshold.
  params.prune_rule = PruneRule::kNegligible;
  negligible.UpdateRelative(sensor, {z}, params, 0.1, 0.01, 1e-6);
  EXPECT_EQ(negligible.size(), 1u);
}

// The bump measurement (execution.bump_sensing): a drive the bumper stopped keeps exactly the modes
// whose predicted disk, grown by their tolerance, touches an obstacle, unmoved (the robot did not
// move), and renormalises; the others could not have bumped. No mode explains it: an empty belief.
TEST(GaussianMixtureTest, ApplyBumpKeepsTheModesThatExplainTheContact) {
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {Polygon{"wall", {Vec2(10, 0), Vec2(11, 0), Vec2(11, 10), Vec2(10, 10)}}}});
  const UnicycleModel model(UnicycleParams{});
  const double r = 0.3;
  const Control drive(0.5, 0.0);  // 5 cm per step
  const Mat3 tight = Mat3::Identity() * 1e-6;  // tolerance: the 5 cm minimum
  // 0: its disk touches the wall after the step (in contact); 1: 3 cm short of it after the step (within the
  // tolerance); 2: facing away from the wall; 3: far from it.
  GaussianMixture gmm({MakeMode(Pose(10 - r - 0.03, 5, 0), 0.25, tight, 0),
                       MakeMode(Pose(10 - r - 0.08, 3, 0), 0.25, tight, 1),
                       MakeMode(Pose(10 - r - 0.03, 7, kPi), 0.25, tight, 2),
                       MakeMode(Pose(4, 5, 0), 0.25, tight, 3)});
  const GaussianMixture before = gmm;
  EXPECT_EQ(gmm.ApplyBump(map, model, drive, r, 3.0, 0.05), 2);
  ASSERT_EQ(gmm.size(), 2u);
  EXPECT_EQ(gmm[0].label, 0);
  EXPECT_EQ(gmm[1].label, 1);
  EXPECT_EQ(gmm[0].g.mean, before[0].g.mean);
  EXPECT_EQ(gmm[1].g.cov, before[1].g.cov);
  EXPECT_NEAR(gmm[0].weight + gmm[1].weight, 1.0, 1e-15);
  EXPECT_NEAR(gmm[0].weight, 0.5, 1e-15);
  // The contact as a measurement (contact_update): a kept mode short of the wall moves towards it, along
  // what its covariance allows (here x), and grows more certain there; the heading does not change.
  Mat3 loose = Mat3::Zero();
  loose.diagonal() << 0.01, 0.01, 1e-4;
  GaussianMixture updated({MakeMode(Pose(10 - r - 0.25, 5, 0), 1.0, loose, 0)});
  EXPECT_EQ(updated.ApplyBump(map, model, drive, r, 3.0, 0.05, 0.5, /*contact_update=*/true), 0);
  ASSERT_EQ(updated.size(), 1u);
  const double gap = 10 - r - updated[0].g.mean.x();  // how far the disk is from touching
  EXPECT_GT(gap, 0.0);
  EXPECT_LT(gap, 0.06);  // about half a step (2.5 cm) short of the wall, from 25 cm
  EXPECT_NEAR(updated[0].g.mean.y(), 5.0, 1e-9);
  EXPECT_NEAR(updated[0].g.mean[2], 0.0, 1e-9);
  const double rz = 0.5 * 0.05 + 0.01;  // the contact's standard deviation: half a step plus 1 cm
  EXPECT_NEAR(updated[0].g.cov(0, 0), loose(0, 0) * rz * rz / (loose(0, 0) + rz * rz), 5e-5);  // scalar Kalman, to the numerical Jacobian
  EXPECT_NEAR(updated[0].g.cov(1, 1), loose(1, 1), 1e-9);
  EXPECT_EQ(Eigen::LLT<Mat3>(updated[0].g.cov).info(), Eigen::Success);
  // An uncertain mode has a wider tolerance: 3 sigma of 0.1 m lets a mode 0.2 m short explain the bump.
  GaussianMixture wide({MakeMode(Pose(10 - r - 0.25, 5, 0), 1.0, Mat3::Identity() * 0.01, 0)});
  EXPECT_EQ(wide.ApplyBump(map, model, drive, r, 3.0, 0.05), 0);
  GaussianMixture none({MakeMode(Pose(4, 5, 0), 1.0, tight, 0)});
  EXPECT_EQ(none.ApplyBump(map, model, drive, r, 3.0, 0.05), 1);
  EXPECT_TRUE(none.empty());
}

// Merge: two modes within the thresholds become one, by moment matching (mean, sum w (P + d d^T), weight).
TEST(GaussianMixtureTest, MergeByMomentMatching) {
  Mat3 p0, p1;
  p0 << 0.010, 0.002, 0.001, 0.002, 0.020, 0.000, 0.001, 0.000, 0.003;
  p1 << 0.015, -0.001, 0.000, -0.001, 0.012, 0.002, 0.000, 0.002, 0.004;
  const Pose m0(1.0, 1.0, 0.0), m1(1.02, 1.01, 0.01);
  GaussianMixture gmm({MakeMode(m0, 0.5, p0, 0), MakeMode(m1, 0.3, p1, 1), MakeMode(Pose(5, 5, 0), 0.2, p0, 2)});
  EXPECT_EQ(gmm.Merge(0.05, DegToRad(3)), 1);
  ASSERT_EQ(gmm.size(), 2u);
  const Pose mean = (0.5 * m0 + 0.3 * m1) / 0.8;
  const Pose d0 = m0 - mean, d1 = m1 - mean;
  const Mat3 cov = (0.5 * (p0 + d0 * d0.transpose()) + 0.3 * (p1 + d1 * d1.transpose())) / 0.8;
  EXPECT_LT((gmm[0].g.mean - mean).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((gmm[0].g.cov - cov).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(gmm[0].weight, 0.8, 1e-12);
  EXPECT_EQ(gmm[0].label, 0);  // the heavier part's identity
  EXPECT_NEAR(gmm[1].weight, 0.2, 1e-12);
  EXPECT_EQ(gmm[1].g.mean, Pose(5, 5, 0));
}

// Merging across the +-pi seam: headings 3.13 and -3.13 average to pi, not 0.
TEST(GaussianMixtureTest, MergeWrapsHeadings) {
  const Mat3 p = Mat3::Identity() * 0.01;
  GaussianMixture gmm({MakeMode(Pose(2, 2, 3.13), 0.5, p, 0), MakeMode(Pose(2, 2, -3.13), 0.5, p, 1)});
  EXPECT_EQ(gmm.Merge(0.05, DegToRad(3)), 1);
  ASSERT_EQ(gmm.size(), 1u);
  const double h = gmm[0].g.mean[2];
  EXPECT_GE(h, -kPi);
  EXPECT_LT(h, kPi);
  EXPECT_NEAR(std::abs(h), kPi, 1e-9);
  const double half = kPi - 3.13;  // each heading is this far from pi
  EXPECT_NEAR(gmm[0].g.cov(2, 2), 0.01 + half * half, 1e-12);
  EXPECT_NEAR(gmm[0].g.cov(0, 0), 0.01, 1e-15);
  EXPECT_NEAR(gmm[0].weight, 1.0, 1e-15);
}

// Modes just outside either threshold are not merged; just inside, they are.
TEST(GaussianMixtureTest, MergeRespectsThresholds) {
  const auto merged = [](const Pose& other) {
    GaussianMixture gmm(
        {MakeMode(Pose(1, 1, 0), 0.6, Mat3::Identity() * 1e-3, 0), MakeMode(other, 0.4, Mat3::Identity() * 1e-3, 1)});
    return gmm.Merge(0.05, DegToRad(3));
  };
  EXPECT_EQ(merged(Pose(1.06, 1.0, 0.0)), 0);
  EXPECT_EQ(merged(Pose(1.0, 1.0, DegToRad(4))), 0);
  EXPECT_EQ(merged(Pose(1.0, 1.0, DegToRad(-4))), 0);
  EXPECT_EQ(merged(Pose(1.03, 1.03, 0.0)), 1);
  EXPECT_EQ(merged(Pose(1.0, 1.0, DegToRad(2.5))), 1);
}

// RemoveImpossible drops modes whose mean is inside an obstacle or outside the bounds.
TEST(GaussianMixtureTest, RemoveImpossible) {
  const CollisionMap map(
      World{Bounds{0, 10, 0, 10}, {Polygon{"box", {Vec2(5, 5), Vec2(6, 5), Vec2(6, 6), Vec2(5, 6)}}}});
  GaussianMixture gmm({MakeMode(Pose(5.5, 5.5, 0), 0.4), MakeMode(Pose(2, 2, 0), 0.3), MakeMode(Pose(5, 5.2, 0), 0.1),
                       MakeMode(Pose(-1, 2, 0), 0.1), MakeMode(Pose(8, 8, 0), 0.1)});
  EXPECT_EQ(gmm.RemoveImpossible(map), 3);
  ASSERT_EQ(gmm.size(), 2u);
  EXPECT_EQ(gmm[0].g.mean, Pose(2, 2, 0));
  EXPECT_NEAR(gmm[0].weight, 0.75, 1e-15);
  EXPECT_NEAR(gmm[1].weight, 0.25, 1e-15);
  // If every mode is impossible the belief is kept as it is.
  GaussianMixture none({MakeMode(Pose(5.5, 5.5, 0), 1.0)});
  EXPECT_EQ(none.RemoveImpossible(map), 0);
  EXPECT_EQ(none.size(), 1u);
}

std::vector<Landmark> RandomLandmarks(Rng& rng, int n) {
  std::vector<Landmark> l;
  for (int i = 0; i < n; ++i)
    l.push_back({static_cast<int>(rng.UniformInt(5)), Vec2(rng.Uniform(0, 20), rng.Uniform(0, 10))});
  return l;
}

GaussianMixture RandomMixture(Rng& rng, int n) {
  std::vector<Mode> modes;
  for (int i = 0; i < n; ++i) {
    Mat3 c = Mat3::Zero();
    c.diagonal() << 0.01, 0.01, 0.005;
    modes.push_back(
        MakeMode(Pose(rng.Uniform(1, 19), rng.Uniform(1, 9), rng.Uniform(-kPi, kPi)), rng.Uniform(0.1, 1.0), c, i));
  }
  return GaussianMixture(std::move(modes));
}

// Invariants after many random updates: weights positive summing to 1, SPD covariances, wrapped headings,
// and the prune rule's own: under kPaper no mode below delta_w survives; under kNegligible a mode below
// min(delta_w, prune_relative x w_max) survives only when removing it too would have exceeded the
// mass budget.
class GmmInvariants : public ::testing::TestWithParam<PruneRule> {};

TEST_P(GmmInvariants, UnderRandomUpdates) {
  Rng rng(StreamKey(41, StreamPurpose::kMonteCarlo));
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  const LandmarkSensor sensor(RandomLandmarks(rng, 40), SensorWithRange(2.5), map);
  const UnicycleModel model(UnicycleParams{});
  GmmParams params;
  params.prune_rule = GetParam();
  Pose truth(10, 5, 0);
  GaussianMixture gmm = RandomMixture(rng, 20);
  std::vector<LandmarkObservation> z;
  int updates = 0, multi = 0;
  for (int step = 0; step < 600; ++step) {
    if (gmm.size() <= 1) gmm = RandomMixture(rng, 20);
    const Control u(rng.Uniform(0, 0.5), rng.Uniform(-0.6, 0.6));
    truth = model.Propagate(truth, u, model.SampleNoise(u, rng));
    truth[0] = std::clamp(truth[0], 1.0, 19.0);
    truth[1] = std::clamp(truth[1], 1.0, 9.0);
    gmm.Predict(model, u);
    sensor.ObserveNoisy(truth, rng, &z);
    const GmmUpdateStats stats = gmm.Update(sensor, z, params, model.params().dt_s);
    ++updates;
    multi += gmm.size() > 1;
    double sum = 0.0, wmax = 0.0;
    for (const Mode& m : gmm.modes()) wmax = std::max(wmax, m.weight);
    for (const Mode& m : gmm.modes()) {
      ASSERT_GT(m.weight, 0.0);
      sum += m.weight;
      ASSERT_GE(m.g.mean[2], -kPi);
      ASSERT_LT(m.g.mean[2], kPi);
      ASSERT_EQ(Eigen::LLT<Mat3>(m.g.cov).info(), Eigen::Success);
      ASSERT_LE((m.g.cov - m.g.cov.transpose()).cwiseAbs().maxCoeff(), 1e-12 * m.g.cov.cwiseAbs().maxCoeff());
      if (params.prune_rule == PruneRule::kPaper) {
        ASSERT_GE(m.weight, params.delta_w * (1 - 1e-12));  // pruned below delta_w (the heaviest always exceeds it)
      } else if (m.weight < std::min(params.delta_w, params.prune_relative * wmax) * (1 - 1e-12) &&
                 (params.prune_rule == PruneRule::kNegligible || m.unexplained > 0 ||
                  m.weight < params.prune_strong_relative * wmax * (1 - 1e-12))) {
        // Survived although light (and, under kUnexplained, although it failed to explain something):
        // removing it as well would have exceeded the budget (weights here are renormalised after the
        // removal of pruned_mass).
        ASSERT_GT(stats.pruned_mass + m.weight * (1.0 - stats.pruned_mass), params.prune_mass_budget * (1 - 1e-12));
      }
    }
    ASSERT_NEAR(sum, 1.0, 1e-12) << step;
  }
  EXPECT_GT(multi, 100);
}

INSTANTIATE_TEST_SUITE_P(PruneRules, GmmInvariants,
                         ::testing::Values(PruneRule::kPaper, PruneRule::kNegligible, PruneRule::kUnexplained));

void ExpectIdentical(const GaussianMixture& a, const GaussianMixture& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(std::memcmp(a[i].g.mean.data(), b[i].g.mean.data(), sizeof(double) * 3), 0) << i;
    EXPECT_EQ(std::memcmp(a[i].g.cov.data(), b[i].g.cov.data(), sizeof(double) * 9), 0) << i;
    EXPECT_EQ(std::memcmp(&a[i].weight, &b[i].weight, sizeof(double)), 0) << i;
    EXPECT_EQ(std::memcmp(&a[i].beta, &b[i].beta, sizeof(double)), 0) << i;
    EXPECT_EQ(a[i].label, b[i].label) << i;
  }
}

// Predict and Update give bit-identical mixtures with the serial executor and TBB with 2 and 8 threads.
TEST(GaussianMixtureTest, ExecutorDeterminism) {
  Rng rng(StreamKey(42, StreamPurpose::kMonteCarlo));
  const CollisionMap map(World{Bounds{0, 20, 0, 10}, {}});
  const LandmarkSensor sensor(RandomLandmarks(rng, 60), SensorWithRange(2.5), map);
  const UnicycleModel model(UnicycleParams{});
  GmmParams params;
  params.delta_w = 0.0;  // keep all modes alive (weights are floored at the smallest normal double)
  const GaussianMixture start = RandomMixture(rng, 500);
  const TbbExecutor tbb2(2), tbb8(8);
  ASSERT_EQ(tbb2.NumThreads(), 2);
  ASSERT_EQ(tbb8.NumThreads(), 8);
  GaussianMixture serial = start, two = start, eight = start;
  Pose truth(10, 5, 0.3);
  std::vector<LandmarkObservation> z;
  for (int step = 0; step < 5; ++step) {
    const Control u(0.3, 0.1);
    truth = model.Propagate(truth, u);
    sensor.ObserveNoisy(truth, rng, &z);
    serial.Predict(model, u, Serial());
    two.Predict(model, u, tbb2);
    eight.Predict(model, u, tbb8);
    const GmmUpdateStats s1 = serial.Update(sensor, z, params, 0.1, Serial());
    const GmmUpdateStats s2 = two.Update(sensor, z, params, 0.1, tbb2);
    const GmmUpdateStats s8 = eight.Update(sensor, z, params, 0.1, tbb8);
    EXPECT_EQ(s1.modes_after, s2.modes_after);
    EXPECT_EQ(s1.modes_after, s8.modes_after);
    EXPECT_EQ(s1.pruned, s8.pruned);
    EXPECT_EQ(s1.merged, s8.merged);
    ExpectIdentical(serial, two);
    ExpectIdentical(serial, eight);
  }
  EXPECT_GT(serial.size(), 400u);  // enough modes for several parallel tasks
}

}  // namespace
