// One kidnapped-robot recovery on the built-in six_corridor, through the installed m3p::core only: the
// scenario, the configuration of the nbm3p preset, the world and the episode (sim/episode.hpp).
// Prints the result and exits 0 when the robot localized correctly.

#include <cstdint>
#include <iostream>

#include "m3p/common/executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"

int main() {
  const std::uint64_t seed = 1;
  const m3p::Scenario scenario = m3p::LoadScenario("six_corridor");
  const m3p::PlannerConfig config = m3p::MakePlannerConfig("nbm3p", {}, "consumer");
  const m3p::RecoveryWorld world(scenario, config, seed);
  const m3p::EpisodeResult result =
      m3p::RunEpisode(world, config, m3p::MissionKind::kRecover, seed, m3p::Serial());
  const m3p::RecoveryRecord& r = result.recovery;
  std::cout << "consumer: " << r.scenario << " planner " << r.planner << " seed " << r.seed << ": "
            << r.termination << (r.correct ? " (correct)" : "") << " after " << r.steps << " steps, "
            << r.replans.size() << " replans\n";
  return r.correct ? 0 : 1;
}
