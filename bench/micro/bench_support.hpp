#pragma once
// The shared, lazily built inputs of the micro-benchmarks, defined in bench_main.cpp: the
// six_corridor scenario, its RecoveryWorld, the 6-mode belief of Algorithm 1 at the kidnap pose and
// one cached executor per thread count. Everything is a function of the scenario and Seed().

#include <cstddef>
#include <cstdint>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p_bench {

/// 1, or the environment variable M3P_BENCH_SEED.
std::uint64_t Seed();
const m3p::Scenario& SixCorridor();
const m3p::PlannerConfig& Config();
const m3p::RecoveryWorld& World();
m3p::Pose KidnapPose();
/// The stationary robot's noisy observations at the kidnap pose, as RunRecovery senses them.
m3p::SenseFn KidnapSense();
/// Algorithm 1's belief at the kidnap pose (the six corridor hypotheses).
const m3p::GaussianMixture& KidnapBelief();
/// Index of the mode of KidnapBelief() at the true kidnap pose.
std::size_t KidnapModeIndex();
/// A TbbExecutor for `threads`, built once.
const m3p::Executor& ExecutorFor(int threads);

}  // namespace m3p_bench
