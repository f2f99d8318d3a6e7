// FIRM micro-benchmarks on six_corridor: BuildFirmRoadmap over 80 sampled nodes plus start and goal
// with 10 Monte Carlo runs per edge (the authors' minNodes and the top of their 5-10 runs), the
// offline phase the authors' implementation could not finish (630 s, 18.4 GB without connecting start
// and goal), and the online dynamic programming over a 150-node roadmap that connects them (80 sampled
// nodes often miss a narrow passage; see profiles/FIRM.md). Arg = threads (1, 2) with
// m3p::TbbExecutor, real time; the statistics are identical at every thread count, so both rows do the
// same work.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "m3p/firm/firm.hpp"
#include "m3p/planning/roadmap_nodes.hpp"
#include "m3p/sim/recovery.hpp"

#include "bench_support.hpp"

namespace {

using benchmark::Counter;

constexpr int kSampledNodes = 80;

const m3p::FirmParams& Params() {
  static const m3p::FirmParams params = [] {
    m3p::FirmParams p;
    p.monte_carlo_runs = 10;
    return p;
  }();
  return params;
}

// `count` sampled nodes (stream (seed, kRoadmapNodes)), then start, then goal.
std::vector<m3p::Pose> NodePoses(int count) {
  m3p::RoadmapNodeParams np;
  np.count = count;
  np.clearance_m = Params().node_clearance_m;
  std::vector<m3p::Pose> p =
      m3p::SampleRoadmapNodes(m3p_bench::World().map(), m3p_bench::SixCorridor().robot_radius_m, np, m3p_bench::Seed());
  p.push_back(*m3p_bench::SixCorridor().start);
  p.push_back(*m3p_bench::SixCorridor().goal);
  return p;
}

// The roadmap of the policy benchmark: 150 sampled nodes, which connect start and goal for every seed
// tried (80 do for 4 seeds of 10; see profiles/FIRM.md).
constexpr int kPolicyNodes = 150;
const m3p::FirmRoadmap& PolicyRoadmap() {
  static const m3p::FirmRoadmap rm = m3p::BuildFirmRoadmap(m3p_bench::World().models(), NodePoses(kPolicyNodes),
                                                           Params(), m3p_bench::Seed(), m3p_bench::ExecutorFor(2));
  return rm;
}

void ThreadArgs(benchmark::internal::Benchmark* b) {
  b->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->MeasureProcessCPUTime();
}

// BuildFirmRoadmap: stationary covariances (Riccati recursion per node), candidate edges (capsule and
// nominal-trajectory checks) and the closed-loop Monte Carlo of every edge (TV-LQR, node stabilizer,
// noisy motion and sensing, EKF), parallel over edges.
void BM_BuildFirmRoadmap(benchmark::State& state) {
  const m3p::Executor& ex = m3p_bench::ExecutorFor(static_cast<int>(state.range(0)));
  const m3p::Models models = m3p_bench::World().models();
  const std::vector<m3p::Pose> poses = NodePoses(kSampledNodes);
  m3p::FirmRoadmap rm;
  for (auto _ : state) {
    rm = m3p::BuildFirmRoadmap(models, poses, Params(), m3p_bench::Seed(), ex);
    benchmark::DoNotOptimize(rm.edges.data());
    benchmark::ClobberMemory();
  }
  const double n = static_cast<double>(state.iterations());
  const double runs = static_cast<double>(rm.edges.size()) * Params().monte_carlo_runs;
  state.counters["nodes"] = static_cast<double>(rm.nodes.size());
  state.counters["edges"] = static_cast<double>(rm.edges.size());
  state.counters["edge-runs/s"] = Counter(n * runs, Counter::kIsRate);
  const int start = kSampledNodes, goal = kSampledNodes + 1;
  const m3p::FirmPolicy policy = m3p::SolveFirmPolicy(rm, goal, Params().failure_cost);
  state.counters["start_goal_connected"] = m3p::PolicyPath(rm, policy, start).empty() ? 0.0 : 1.0;
}
BENCHMARK(BM_BuildFirmRoadmap)->Apply(ThreadArgs)->Unit(benchmark::kMillisecond);

// SolveFirmPolicy (value iteration to convergence) to the goal over the 150-node roadmap, and the
// policy's path from the start: the online replanning step after a recovery. Serial.
void BM_SolveFirmPolicy(benchmark::State& state) {
  const m3p::FirmRoadmap& rm = PolicyRoadmap();
  const int start = kPolicyNodes, goal = kPolicyNodes + 1;
  m3p::FirmPolicy policy;
  for (auto _ : state) {
    policy = m3p::SolveFirmPolicy(rm, goal, Params().failure_cost);
    benchmark::DoNotOptimize(policy.cost_to_go.data());
  }
  state.counters["solves/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["edges"] = static_cast<double>(rm.edges.size());
  state.counters["iterations"] = policy.iterations;
  state.counters["path_nodes"] = static_cast<double>(m3p::PolicyPath(rm, policy, start).size());
  state.counters["cost_to_go"] = policy.cost_to_go[start];
}
BENCHMARK(BM_SolveFirmPolicy)->Unit(benchmark::kMicrosecond);

}  // namespace
