// The active-localization baselines of issue 21 (planning/greedy_localization.hpp) and the search
// they share (planning/local_search.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/local_search.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

GaussianMixture PaperPoseBelief(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed) {
  const Pose truth = *world.scenario().kidnap;
  const SenseFn sense = [&](int it, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
    world.sensor().ObserveNoisy(truth, rng, z);
  };
  return GenerateInitialBelief(world.map(), world.scenario().robot_radius_m, world.sensor(), world.motion(),
                               config.gmm, config.initial_belief, seed, sense)
      .belief;
}

TEST(LocalSearch, DebugPaperPose) {
  const PlannerConfig config = MakePlannerConfig("nbm3p", {}, "test");
  const RecoveryWorld world(test::SixCorridor(), config, 1);
  const GaussianMixture belief = PaperPoseBelief(world, config, 1);
  ASSERT_EQ(belief.size(), 6u);
  const LocalSearchResult s =
      SearchLocalPaths(belief, world.models(), config.local_search, config.gmm.measurement, 0.05, true, Serial());
  double longest = 0;
  int informative = 0, hits = 0;
  for (std::size_t n = 0; n < s.nodes.size(); ++n) {
    longest = std::max(longest, s.nodes[n].length_m);
    informative += s.nodes[n].groups > 1;
    for (char c : s.collided[n]) hits += c;
  }
  std::cout << "nodes " << s.nodes.size() << " longest " << longest << " informative " << informative << " hits "
            << hits << " truncated " << s.truncated << "\n";
  for (std::size_t n = 0; n < std::min<std::size_t>(s.nodes.size(), 30); ++n)
    std::cout << n << ": " << s.nodes[n].rel.transpose() << " len " << s.nodes[n].length_m << " groups "
              << s.nodes[n].groups << "\n";
}

}  // namespace
}  // namespace m3p
