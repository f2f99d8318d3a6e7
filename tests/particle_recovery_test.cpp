// The particle-filter baseline in recoveries on six_corridor: as the planner's belief (presets pf and
// pf-random: NBM3P's phases on the filter's clusters) it converges to the true pose on at least 9 of
// 10 seeds at the default particle budget; as a shadow it receives exactly the episode's controls and
// observations, leaves the episode unchanged, and matches an offline filter run on the recorded data;
// both are bit-identical across thread counts.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <optional>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/belief/particle_belief.hpp"
#include "m3p/sim/recovery.hpp"
#include "m3p/sim/recovery.hpp"
#include "m3p/sim/shadow_filter.hpp"
#include "test_support.hpp"

namespace {

using namespace m3p;
using test::SixCorridor;

PlannerConfig Preset(const std::string& name, std::vector<std::pair<std::string, std::string>> overrides = {}) {
  return MakePlannerConfig(name, overrides, "test");
}

TEST(ParticleRecoveryConfig, PresetsAndParameters) {
  const PlannerConfig pf = Preset("pf");
  EXPECT_EQ(pf.belief, "particles");
  EXPECT_EQ(pf.planner, "nbm3p");
  const PlannerConfig pfr = Preset("pf-random");
  EXPECT_EQ(pfr.belief, "particles");
  EXPECT_EQ(pfr.planner, "random");
  EXPECT_EQ(Preset("nbm3p").belief, "gmm");
  const PlannerConfig c = Preset("nbm3p", {{"shadow_pf.enabled", "true"}, {"pf.particles_min", "1000"}});
  EXPECT_TRUE(c.shadow_pf.enabled);
  EXPECT_EQ(c.particle_filter.min_particles, 1000u);
  EXPECT_THROW(Preset("nbm3p", {{"belief", "kalman"}}), InputError);
  EXPECT_THROW(Preset("nbm3p", {{"pf.kernel_decay", "1.5"}}), InputError);
  // The registry's defaults are the structs' own.
  const ParamInfo* p = FindPlannerParam("pf.particles_min");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->get(PlannerConfig{}), std::to_string(ParticleFilterParams{}.min_particles));
}

// Clusters become modes: only the hypotheses (>= min_cluster_weight), weights renormalised, every
// covariance symmetric positive definite (the floor kernel is added), labels the ranks.
TEST(ParticleRecoveryConfig, ModesFromClusters) {
  ParticleFilterParams p;
  std::vector<ParticleCluster> clusters(3);
  clusters[0].weight = 0.6;
  clusters[0].mean = Pose(1, 2, 0.5);
  clusters[0].cov.diagonal() << 0.01, 0.02, 0.001;
  clusters[1].weight = 0.395;
  clusters[1].mean = Pose(5, 2, -3.0);  // all particles identical: zero covariance
  clusters[2].weight = 0.005;           // below 1%: not a hypothesis
  const GaussianMixture modes = ModesFromClusters(clusters, p);
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_NEAR(modes[0].weight, 0.6 / 0.995, 1e-12);
  EXPECT_NEAR(modes[1].weight, 0.395 / 0.995, 1e-12);
  EXPECT_EQ(modes[0].label, 0);
  EXPECT_EQ(modes[1].label, 1);
  EXPECT_EQ(modes[1].g.mean, clusters[1].mean);
  for (const Mode& m : modes.modes()) {
    EXPECT_EQ(m.g.cov, m.g.cov.transpose());
    EXPECT_EQ(Eigen::LLT<Mat3>(m.g.cov).info(), Eigen::Success);
  }
  EXPECT_NEAR(modes[0].g.cov(0, 0), 0.01 + p.kernel.sigma_m * p.kernel.sigma_m, 1e-15);
}

// The acceptance test: NBM3P on the particle filter (preset pf, the default budget of
// pf.particles_min = 3,000 particles after a 100,000-particle global lattice) localizes correctly
// from the paper's kidnap pose on at least 9 of 10 seeds.
TEST(ParticleRecovery, ConvergesToTheTruePoseOnNineOfTenSeeds) {
  const PlannerConfig config = Preset("pf");
  const TbbExecutor ex(2);
  int correct = 0, wrong = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const RecoveryWorld world(SixCorridor(), config, seed);
    const RecoveryRecord r = RunRecovery(world, config, seed, ex);
    EXPECT_EQ(r.belief, "particles");
    EXPECT_FALSE(r.collided) << seed;
    ASSERT_EQ(r.particle_history.size(), r.mode_history.size()) << seed;
    EXPECT_EQ(r.particle_history.size(), static_cast<std::size_t>(r.steps + 1)) << seed;
    EXPECT_GE(r.replans.size(), 1u);
    correct += r.correct;
    wrong += r.localized && !r.correct;
    std::printf("seed %llu: %s after %d steps, error %.3f m, %zu replans\n", static_cast<unsigned long long>(seed),
                r.correct ? "correct" : (r.localized ? "WRONG" : "not localized"), r.steps, r.final_error_m,
                r.replans.size());
  }
  EXPECT_GE(correct, 9);
  EXPECT_LE(wrong, 1);
}

// The random policy on particles is the same loop with another policy choice.
TEST(ParticleRecovery, RandomPolicyOnParticlesRuns) {
  const PlannerConfig config = Preset("pf-random");
  const std::uint64_t seed = 3;
  const RecoveryWorld world(SixCorridor(), config, seed);
  const RecoveryRecord r = RunRecovery(world, config, seed, Serial());
  EXPECT_EQ(r.planner, "random");
  EXPECT_EQ(r.belief, "particles");
  EXPECT_GE(r.replans.size(), 1u);
  EXPECT_FALSE(r.termination.empty());
}

// Records every measurement update's data of an episode, as the shadow receives it.
struct DataRecorder : EpisodeObserver {
  struct Entry {
    int step;
    std::optional<Control> control;
    std::vector<LandmarkObservation> z;
  };
  std::vector<Entry> entries;
  std::vector<Pose> truth_after_step;  // OnStep's true pose
  void OnSensorData(int step, const Control* control, const std::vector<LandmarkObservation>& z) override {
    entries.push_back({step, control ? std::optional<Control>(*control) : std::nullopt, z});
  }
  void OnStep(int, const Pose& truth, const GaussianMixture&) override { truth_after_step.push_back(truth); }
};

// The shadow on a recorded episode: (1) the episode is unchanged by it, (2) it received exactly the
// episode's data (the observer after it sees the same calls), (3) its particles equal an offline
// filter's run on the recorded data, bit for bit, (4) it localizes correctly on seed 1 by the time
// the mixture does, and its record is consistent.
TEST(ShadowFilter, RunsOnTheRecordedEpisodeWithoutChangingIt) {
  const std::uint64_t seed = 1;
  const PlannerConfig plain = Preset("nbm3p");
  const PlannerConfig shadowed = Preset("nbm3p", {{"shadow_pf.enabled", "true"}});
  const RecoveryWorld world(SixCorridor(), plain, seed);
  DataRecorder without, with;
  const RecoveryRecord a = RunRecovery(world, plain, seed, Serial(), &without);
  const RecoveryRecord b = RunRecovery(world, shadowed, seed, Serial(), &with);
  // (1) The same episode.
  EXPECT_FALSE(a.shadow_enabled);
  EXPECT_TRUE(b.shadow_enabled);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.mode_history, b.mode_history);
  EXPECT_EQ(a.final_true_pose, b.final_true_pose);
  EXPECT_EQ(a.final_estimate, b.final_estimate);
  ASSERT_EQ(a.replans.size(), b.replans.size());
  for (std::size_t i = 0; i < a.replans.size(); ++i) EXPECT_EQ(a.replans[i].scores, b.replans[i].scores);
  // (2) The data: Algorithm 1's observations without a control, then one entry per executed step.
  ASSERT_EQ(with.entries.size(), without.entries.size());
  ASSERT_EQ(with.entries.size(), static_cast<std::size_t>(a.initial_iterations + a.steps));
  for (std::size_t i = 0; i < with.entries.size(); ++i) {
    const bool stationary = static_cast<int>(i) < a.initial_iterations;
    EXPECT_EQ(with.entries[i].control.has_value(), !stationary) << i;
    EXPECT_EQ(with.entries[i].step, stationary ? 0 : static_cast<int>(i) - a.initial_iterations + 1) << i;
    ASSERT_EQ(with.entries[i].z.size(), without.entries[i].z.size()) << i;
    for (std::size_t j = 0; j < with.entries[i].z.size(); ++j) {
      EXPECT_EQ(with.entries[i].z[j].id, without.entries[i].z[j].id);
      EXPECT_EQ(with.entries[i].z[j].range_m, without.entries[i].z[j].range_m);
      EXPECT_EQ(with.entries[i].z[j].bearing_rad, without.entries[i].z[j].bearing_rad);
    }
  }
  // (3) An offline filter on the recorded data ends where the shadow ended.
  ParticleFilter offline = MakeParticleFilter(world, shadowed, seed);
  offline.InitializeGlobal();
  int converged_at = -1;
  for (std::size_t i = 0; i < without.entries.size(); ++i) {
    if (without.entries[i].control) offline.Predict(*without.entries[i].control);
    offline.Update(without.entries[i].z, shadowed.gmm.measurement);
    if (converged_at < 0 && offline.Converged()) converged_at = without.entries[i].step;
  }
  const ShadowFilterRecord& s = b.shadow_pf;
  EXPECT_EQ(s.updates, static_cast<int>(without.entries.size()));
  EXPECT_EQ(s.particle_history.back(), static_cast<int>(offline.size()));
  const std::vector<ParticleCluster> c = Hypotheses(offline.Clusters(), shadowed.particle_filter);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(s.final_estimate, c.front().mean);
  EXPECT_EQ(s.localized_step, converged_at);
  // (4) The outcome on this seed (measured: the shadow converges at the mixture's last step).
  EXPECT_TRUE(s.localized);
  EXPECT_TRUE(s.correct);
  EXPECT_FALSE(s.localized && !s.correct);
  EXPECT_TRUE(s.converged_at_end);
  EXPECT_LE(s.localized_step, b.steps);
  EXPECT_LT(s.final_error_m, 0.1);
  EXPECT_EQ(s.particle_history.size(), s.cluster_history.size());
  EXPECT_GT(s.initial_particles, 90000u);
  EXPECT_GT(s.step_compute_s, 0.0);
  EXPECT_GT(b.belief_update_s, 0.0);
}

// Bit-identical at any thread count: the PF-belief recovery and the shadow.
TEST(ParticleRecovery, IdenticalAcrossThreadCounts) {
  const std::uint64_t seed = 4;
  const PlannerConfig config = Preset("pf", {{"shadow_pf.enabled", "true"}, {"execution.max_steps", "300"}});
  const RecoveryWorld world(SixCorridor(), config, seed);
  const RecoveryRecord serial = RunRecovery(world, config, seed, Serial());
  const TbbExecutor ex(2);
  const RecoveryRecord two = RunRecovery(world, config, seed, ex);
  EXPECT_EQ(serial.steps, two.steps);
  EXPECT_EQ(serial.mode_history, two.mode_history);
  EXPECT_EQ(serial.particle_history, two.particle_history);
  EXPECT_EQ(serial.final_true_pose, two.final_true_pose);
  EXPECT_EQ(serial.final_estimate, two.final_estimate);
  ASSERT_EQ(serial.replans.size(), two.replans.size());
  for (std::size_t i = 0; i < serial.replans.size(); ++i) EXPECT_EQ(serial.replans[i].scores, two.replans[i].scores);
  EXPECT_EQ(serial.shadow_pf.final_estimate, two.shadow_pf.final_estimate);
  EXPECT_EQ(serial.shadow_pf.particle_history, two.shadow_pf.particle_history);
}

}  // namespace
