// The MRPT particle-filter peer (bench/peers, issue 20): the textbook landmark likelihood on known
// answers, MRPT's filter weighing particles with m3p's shared likelihood exactly as m3p does, and one
// episode replayed through every filter (m3p exact and grid bit for bit alike; MRPT's KLD-sampling
// within its clamps). Built only when CMake finds mrpt-slam; with CI=true CMake requires it.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "episode_data.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"
#include "mrpt_mcl.hpp"

namespace m3p {
namespace {

TEST(MrptPeer, TextbookLikelihoodKnownAnswers) {
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const LandmarkSensor& sensor = world.sensor();
  const SensorParams& sp = sensor.params();
  const Landmark& l = sensor.landmarks().front();
  // A pose 1 m west of the landmark, facing it: its exact observation scores the Gaussian's peak.
  const Pose x(l.position.x() - 1.0, l.position.y(), 0.0);
  const std::vector<LandmarkObservation> exact = {{l.id, 1.0, 0.0}};
  const double sr = sp.eta_range * 1.0 + sp.sigma_range_m, sb = sp.eta_bearing * 1.0 + sp.sigma_bearing_rad;
  EXPECT_NEAR(TextbookLandmarkLogLikelihood(sensor, exact, x), -std::log(2 * kPi * sr * sb), 1e-9);
  // One sigma off in range and in bearing: half a unit of log-likelihood each below the peak.
  const std::vector<LandmarkObservation> off = {{l.id, 1.0 + sr, sb}};
  EXPECT_NEAR(TextbookLandmarkLogLikelihood(sensor, off, x), -std::log(2 * kPi * sr * sb) - 1.0, 1e-9);
  // An ID no landmark carries scores the outlier density; so does a reading far from every look-alike.
  const std::vector<LandmarkObservation> unknown = {{-12345, 1.0, 0.0}};
  EXPECT_NEAR(TextbookLandmarkLogLikelihood(sensor, unknown, x), -std::log(sp.range_m * 2 * kPi), 1e-12);
  const std::vector<LandmarkObservation> far = {{l.id, 1.0, 0.0}};
  EXPECT_NEAR(TextbookLandmarkLogLikelihood(sensor, far, Pose(-500.0, -500.0, 0.0)), -std::log(sp.range_m * 2 * kPi),
              1e-12);
  // Observations add.
  const std::vector<LandmarkObservation> both = {exact[0], unknown[0]};
  EXPECT_NEAR(TextbookLandmarkLogLikelihood(sensor, both, x),
              -std::log(2 * kPi * sr * sb) - std::log(sp.range_m * 2 * kPi), 1e-9);
}

TEST(MrptPeer, MrptWeighsWithTheSharedLikelihoodAsM3pDoes) {
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  Rng rng(StreamKey(20, StreamPurpose::kMonteCarlo));
  std::vector<LandmarkObservation> z;
  world.sensor().ObserveNoisy(*sc.kidnap, rng, &z);
  ASSERT_FALSE(z.empty());
  std::vector<Pose> poses;
  for (int i = 0; i < 500; ++i)
    poses.emplace_back((*sc.kidnap)[0] + 0.2 * rng.Normal(), (*sc.kidnap)[1] + 0.2 * rng.Normal(),
                       WrapAngle((*sc.kidnap)[2] + 0.1 * rng.Normal()));
  MrptMcl mcl(world.sensor(), world.motion(), config.particle_filter, config.gmm.measurement, MrptLikelihood::kShared, 1);
  mcl.SetParticles(poses, std::vector<double>(poses.size(), 0.0));
  mcl.WeighOnly(z);
  const std::vector<double> w = mcl.log_weights();
  const ParticleLikelihood ours(world.sensor(), config.gmm.measurement, config.particle_filter.kernel);
  // MRPT carries ranges and bearings as floats: the fits agree to well below a unit of D^2.
  for (std::size_t i = 0; i < poses.size(); ++i) {
    std::vector<LandmarkObservation> zf;
    for (const LandmarkObservation& o : z)
      zf.push_back({o.id, static_cast<double>(static_cast<float>(o.range_m)),
                    static_cast<double>(static_cast<float>(o.bearing_rad))});
    EXPECT_NEAR(w[i], -0.5 * ours.Fit(zf, poses[i]).mahalanobis_sq, 1e-9) << i;
  }
}

TEST(MrptPeer, OneEpisodeThroughEveryFilter) {
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config = MakePlannerConfig("nbm3p", {}, "test", "planner", "set");
  const std::uint64_t seed = 3;
  const PlannerConfig effective = EffectiveConfig(sc, config);
  const RecoveryWorld world(sc, effective, seed);
  const EpisodeData data = RecordEpisode(world, effective, seed, Serial());
  ASSERT_TRUE(data.record.correct);
  int updates = 0;
  for (const EpisodeData::Event& e : data.events) updates += e.data;
  const ReplayResult exact = ReplayOurs(world, effective, data, ParticleLikelihoodKind::kExact, seed, Serial());
  const ReplayResult grid = ReplayOurs(world, effective, data, ParticleLikelihoodKind::kGrid, seed, Serial());
  EXPECT_EQ(exact.updates, updates);
  EXPECT_EQ(exact.localized, grid.localized);
  EXPECT_EQ(exact.localized_step, grid.localized_step);
  EXPECT_EQ(exact.correct, grid.correct);
  EXPECT_EQ(exact.particle_updates, grid.particle_updates);  // the same counts at every update
  for (MrptLikelihood kind : {MrptLikelihood::kShared, MrptLikelihood::kTextbook}) {
    const ReplayResult m = ReplayMrpt(world, effective, data, kind, seed);
    EXPECT_EQ(m.updates, updates);
    EXPECT_EQ(m.initial_particles, exact.initial_particles);
    // After the first update KLD-sampling keeps the count within m3p's clamps.
    const double later = (m.particle_updates - static_cast<double>(m.initial_particles)) / (m.updates - 1);
    EXPECT_GE(later, static_cast<double>(effective.particle_filter.min_particles));
    EXPECT_LE(later, static_cast<double>(effective.particle_filter.max_particles));
    // The same data twice: the same result (MRPT's generator is seeded from the seed).
    const ReplayResult again = ReplayMrpt(world, effective, data, kind, seed);
    EXPECT_EQ(m.localized_step, again.localized_step);
    EXPECT_EQ(m.particle_updates, again.particle_updates);
  }
}

}  // namespace
}  // namespace m3p
