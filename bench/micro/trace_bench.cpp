// Task traces (common/trace.hpp, issue 18): what a span costs while tracing is off (the default: one
// relaxed atomic load and a branch), and Algorithm 1 on 2 threads with tracing off and on, side by side
// in one run.
#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/trace.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace {

// A phase span and a task span per iteration, tracing off.
void BM_TraceSpanOff(benchmark::State& state) {
  for (auto _ : state) {
    m3p::trace::Span phase("bench.phase");
    phase.Arg("i", 1);
    m3p::trace::Span task("bench.phase", "task");
    benchmark::DoNotOptimize(&phase);
    benchmark::DoNotOptimize(&task);
  }
}
BENCHMARK(BM_TraceSpanOff);

// Algorithm 1 at six_corridor's kidnap pose on 2 threads (its prefilter hands out about 70 tasks and
// its updates a few): arg 0 tracing off, 1 on (each iteration's trace started and stopped, as `m3p run
// --trace` does once per episode).
void BM_InitialBeliefTraced(benchmark::State& state) {
  const bool on = state.range(0) != 0;
  const m3p::Executor& ex = m3p_bench::ExecutorFor(2);
  const m3p::PlannerConfig config;
  static const m3p::RecoveryWorld world(m3p_bench::SixCorridor(), config, m3p_bench::Seed());
  const m3p::SenseFn sense = m3p_bench::KidnapSense();
  std::size_t spans = 0;
  for (auto _ : state) {
    if (on) m3p::trace::Start();
    const m3p::InitialBeliefResult r =
        m3p::GenerateInitialBelief(world.map(), m3p_bench::SixCorridor().robot_radius_m, world.sensor(),
                                   world.motion(), config.gmm, config.initial_belief, m3p_bench::Seed(), sense, ex);
    if (on) spans = m3p::trace::Stop().size();
    benchmark::DoNotOptimize(r);
  }
  state.counters["spans"] = static_cast<double>(spans);
}
BENCHMARK(BM_InitialBeliefTraced)->ArgName("trace")->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
