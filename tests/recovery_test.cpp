// End-to-end tests on the paper's 6-corridor world: Algorithm 1 finds the six corridor hypotheses,
// a recovery is identical at 1, 2 and 8 threads, and NBM3P localizes the robot to the true corridor.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <iostream>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::SixCorridor;

// A lone landmark in an empty room: Algorithm 1's modes are poses that see it alike (a ring about
// it). Range and bearing do not change when the pose rotates about the landmark, so no look says
// anything about that rotation; the sequential updates, each linearised at a different estimate,
// still gain information about it. The batch refit (initial_belief.batch_refit_iterations) leaves
// each mode with Sigma_0's information along it; without it (the negative control) modes hold
// several times Sigma_0's.
TEST(InitialBelief, BatchRefitKeepsSigmaZeroAlongTheRotationAboutALoneLandmark) {
  Scenario lone = SixCorridor();
  lone.world = World{Bounds{0, 5, 0, 5}, {}};
  lone.landmarks = {Landmark{7, Vec2(2.5, 2.5)}};
  const Pose truth(2.0, 2.1, 0.3);  // 0.64 m from the landmark
  PlannerConfig config;
  for (int refit : {0, 5}) {
    config.initial_belief.batch_refit_iterations = refit;
    const RecoveryWorld world(lone, config, 3);
    const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
      Rng rng(3, StreamPurpose::kInitialSensing, {static_cast<std::uint64_t>(it)});
      world.sensor().ObserveNoisy(truth, rng, z);
    };
    const InitialBeliefResult r = GenerateInitialBelief(world.map(), lone.robot_radius_m, world.sensor(),
                                                        world.motion(), config.gmm, config.initial_belief, 3, sense);
    ASSERT_GT(r.belief.size(), 3u);
    Mat3 sigma0 = Mat3::Zero();
    sigma0(0, 0) = sigma0(1, 1) = std::pow(config.initial_belief.sigma_position_m, 2);
    sigma0(2, 2) = std::pow(config.initial_belief.sigma_heading_rad, 2);
    const Vec2 l = lone.landmarks[0].position;
    double largest = 0.0;
    for (const Mode& m : r.belief.modes()) {
      const Eigen::Vector3d n = RotationAboutLandmark(m.g.mean, l);
      const double ratio = n.dot(m.g.cov.ldlt().solve(n)) / n.dot(sigma0.ldlt().solve(n));
      largest = std::max(largest, ratio);
      if (refit > 0) EXPECT_NEAR(ratio, 1.0, 0.01) << "mode " << m.label << " at " << m.g.mean.transpose();
    }
    if (refit == 0) EXPECT_GT(largest, 2.0) << "the sequential updates' spurious information (negative control)";
  }
}

// Algorithm 1 from the paper's kidnap pose yields exactly the six look-alike corridor poses, with
// equal weights (the world is symmetric, so every hypothesis explains the observations equally).
TEST(InitialBelief, FindsTheSixCorridorHypotheses) {
  const PlannerConfig config;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RecoveryWorld world(SixCorridor(), config, seed);
    const Pose truth = *SixCorridor().kidnap;
    const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
      Rng rng(seed, StreamPurpose::kInitialSensing, {static_cast<std::uint64_t>(it)});
      world.sensor().ObserveNoisy(truth, rng, z);
    };
    const InitialBeliefResult r = GenerateInitialBelief(world.map(), SixCorridor().robot_radius_m, world.sensor(),
                                                        world.motion(), config.gmm, config.initial_belief, seed, sense);
    ASSERT_EQ(r.belief.size(), 6u) << "seed " << seed;
    EXPECT_TRUE(r.converged);
    const std::vector<Pose> expected = {{6.5, 37, 1.57},       {7.5, 1, 1.57 - kPi}, {14.5, 37, 1.57},
                                        {15.5, 1, 1.57 - kPi}, {22.5, 37, 1.57},     {23.5, 1, 1.57 - kPi}};
    double wsum = 0.0;
    for (std::size_t i = 0; i < 6; ++i) {
      const Mode& m = r.belief[i];  // labels are sorted by x, then y
      EXPECT_LT((Position(m.g.mean) - Position(expected[i])).norm(), 0.05) << "mode " << i << " seed " << seed;
      EXPECT_LT(std::abs(WrapAngle(m.g.mean[2] - expected[i][2])), 0.03) << "mode " << i;
      EXPECT_NEAR(m.weight, 1.0 / 6.0, 0.02) << "mode " << i;
      wsum += m.weight;
      Eigen::LLT<Mat3> llt(m.g.cov);
      EXPECT_EQ(llt.info(), Eigen::Success);
    }
    EXPECT_NEAR(wsum, 1.0, 1e-12);
  }
}

void ExpectSameEpisode(const RecoveryRecord& a, const RecoveryRecord& b) {
  EXPECT_EQ(a.mode_history, b.mode_history);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.final_true_pose, b.final_true_pose);
  EXPECT_EQ(a.final_estimate, b.final_estimate);
  EXPECT_EQ(a.initial_mode_means, b.initial_mode_means);
  ASSERT_EQ(a.replans.size(), b.replans.size());
  for (std::size_t i = 0; i < a.replans.size(); ++i) {
    EXPECT_EQ(a.replans[i].step, b.replans[i].step);
    EXPECT_EQ(a.replans[i].targets, b.replans[i].targets);
    EXPECT_EQ(a.replans[i].candidate_labels, b.replans[i].candidate_labels);
    EXPECT_EQ(a.replans[i].chosen, b.replans[i].chosen);
    EXPECT_EQ(a.replans[i].chosen_steps, b.replans[i].chosen_steps);
    EXPECT_EQ(a.replans[i].scores, b.replans[i].scores);  // bit-identical
  }
}

// The same seed gives the same trajectory, modes and chosen policies with 1, 2 or 8 threads (and
// with the serial executor): no random stream depends on scheduling.
TEST(Recovery, IdenticalAcrossThreadCounts) {
  const PlannerConfig config;
  const std::uint64_t seed = 5;
  const RecoveryWorld world(SixCorridor(), config, seed);
  const RecoveryRecord serial = RunRecovery(world, config, seed, Serial());
  ASSERT_GT(serial.replans.size(), 1u);
  for (int threads : {1, 2, 8}) {
    SCOPED_TRACE(threads);
    const TbbExecutor ex(threads);
    ExpectSameEpisode(serial, RunRecovery(world, config, seed, ex));
  }
}

// Different seeds give different episodes (the seed really drives the noise).
TEST(Recovery, SeedChangesTheEpisode) {
  const PlannerConfig config;
  const RecoveryRecord a = RunRecovery(SixCorridor(), config, 11, Serial());
  const RecoveryRecord b = RunRecovery(SixCorridor(), config, 12, Serial());
  EXPECT_NE(a.final_true_pose, b.final_true_pose);
}

// The acceptance test: from the paper's kidnap pose, at least 9 of 10 seeds localize to the
// true corridor without collision.
TEST(Recovery, LocalizesToTheTrueCorridorOnSixCorridor) {
  const PlannerConfig config;
  const TbbExecutor ex(2);
  int good = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const RecoveryRecord r = RunRecovery(SixCorridor(), config, seed, ex);
    std::cout << "seed " << seed << ": " << r.termination << (r.correct ? " correct" : " WRONG") << ", " << r.steps
              << " steps, " << r.replans.size() << " replans, error " << r.final_error_m << " m, planning "
              << r.planning_compute_s << " s\n";
    EXPECT_FALSE(r.collided) << "seed " << seed;
    EXPECT_EQ(r.initial_modes, 6) << "seed " << seed;
    if (r.correct && !r.collided) ++good;
  }
  EXPECT_GE(good, 9);
}

// The random-policy baseline runs on the same machinery and terminates.
TEST(Recovery, RandomPolicyBaselineRuns) {
  PlannerConfig config;
  config.planner = "random";
  const RecoveryRecord r = RunRecovery(SixCorridor(), config, 3, Serial());
  EXPECT_EQ(r.planner, "random");
  EXPECT_FALSE(r.replans.empty());
  EXPECT_TRUE(r.termination == "localized" || r.termination == "step_limit" || r.termination == "collision");
}

}  // namespace
