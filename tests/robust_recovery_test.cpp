#include <gtest/gtest.h>

#include <cstdio>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/sim/kidnap_poses.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace {
using namespace m3p;
using test::SixCorridor;

TEST(Scratch, DISABLED_Primitives) {
  const PlannerConfig config;
  const char* env = std::getenv("POSE");
  Pose truth(25, 28.5, 3.14);
  if (env) std::sscanf(env, "%lf,%lf,%lf", &truth[0], &truth[1], &truth[2]);
  const std::uint64_t seed = 1;
  const RecoveryWorld world(SixCorridor(), config, seed);
  const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing, {static_cast<std::uint64_t>(it)});
    world.sensor().ObserveNoisy(truth, rng, z);
  };
  const InitialBeliefResult r = GenerateInitialBelief(world.map(), SixCorridor().robot_radius_m, world.sensor(),
                                                      world.motion(), config.gmm, config.initial_belief, seed, sense);
  std::printf("modes %zu survivors %zu iterations %d\n", r.belief.size(), r.prefilter_survivors, r.iterations);
  ExplorationParams ep;
  ep.drives_m = {0.25, 0.5, 1.0, 2.0, 3.0};
  const ExplorationChoice c = ChooseExplorationMotion(r.belief, world.models(), ep, config.gmm.measurement);
  for (std::size_t p = 0; p < c.motions.size(); ++p)
    std::printf("%2zu turn %6.1f drive %4.2f risk %.4f info %.4f%s\n", p, RadToDeg(c.motions[p].turn_rad),
                c.motions[p].drive_m, c.motions[p].risk, c.motions[p].information, int(p) == c.best ? " *" : "");
}

TEST(Scratch, DISABLED_KidnapCensus) {
  const PlannerConfig config;
  const std::uint64_t seed = 1;
  const RecoveryWorld world(SixCorridor(), config, seed);
  const int n = std::getenv("N") ? std::atoi(std::getenv("N")) : 100;
  std::vector<int> hist(10, 0);
  for (int k = 0; k < n; ++k) {
    const Pose truth = RandomKidnapPose(world.map(), SixCorridor().robot_radius_m, 7, k);
    std::vector<int> vis;
    world.sensor().VisibleLandmarks(truth, &vis);
    const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
      Rng rng(seed, StreamPurpose::kInitialSensing, {static_cast<std::uint64_t>(it)});
      world.sensor().ObserveNoisy(truth, rng, z);
    };
    const InitialBeliefResult r = GenerateInitialBelief(world.map(), SixCorridor().robot_radius_m, world.sensor(),
                                                        world.motion(), config.gmm, config.initial_belief, seed, sense);
    hist[std::min<std::size_t>(vis.size(), 9)]++;
    std::printf("%3d (%6.2f %6.2f %6.2f) sees %zu modes %zu\n", k, truth[0], truth[1], truth[2], vis.size(),
                r.belief.size());
  }
  for (int i = 0; i < 10; ++i) std::printf("sees %d: %d\n", i, hist[i]);
}

}  // namespace
