// Planning micro-benchmarks: the phases of one NBM3P replan on the 6-mode belief of the kidnap pose
// (Algorithm 1, Algorithm 4 targets, RRT* candidates, the Algorithm 6 rollout matrix) and the whole
// recovery. Phases that run on an Executor take Arg = threads (1, 2) with m3p::TbbExecutor and are
// timed in real time (UseRealTime), so the /threads:1 and /threads:2 rows of one run give the
// parallel speed-up side by side. Results are independent of the thread count by design (see
// core/m3p/common/executor.hpp), so both rows do the same work.

#include <benchmark/benchmark.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/ceres_smoother.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/planning/path_tracking.hpp"
#include "m3p/sim/recovery.hpp"

#include "bench_support.hpp"

namespace {

using benchmark::Counter;
using m3p_bench::Config;
using m3p_bench::KidnapBelief;
using m3p_bench::World;

const m3p::Nbm3pPlanner& Planner() {
  static const m3p::Nbm3pPlanner planner(Config().nbm3p);
  return planner;
}

// The planning context of the first replan (replan_index 0), as RunRecovery builds it.
m3p::PlanningContext Context(const m3p::Executor& ex) {
  static const std::unique_ptr<m3p::PathPostProcessor> post =
      m3p::MakePathPostProcessor(Config().path_post_processor, World().map(), Config().ceres);
  m3p::PlanningContext ctx;
  ctx.models = World().models();
  ctx.graph = &World().graph();
  ctx.gmm = &Config().gmm;
  ctx.post_processor = post.get();
  ctx.executor = &ex;
  ctx.seed = m3p_bench::Seed();
  ctx.replan_index = 0;
  return ctx;
}

const std::vector<int>& KidnapTargets() {
  static const std::vector<int> targets = Planner().SelectTargets(KidnapBelief(), Context(m3p::Serial()));
  return targets;
}

const std::vector<m3p::CandidatePolicy>& KidnapCandidates() {
  static const std::vector<m3p::CandidatePolicy> candidates =
      Planner().GenerateCandidates(KidnapBelief(), KidnapTargets(), Context(m3p::Serial()));
  return candidates;
}

// Index of the candidate planned from the mode at the true kidnap pose (0 if it has none).
std::size_t KidnapCandidateIndex() {
  const std::vector<m3p::CandidatePolicy>& c = KidnapCandidates();
  for (std::size_t j = 0; j < c.size(); ++j)
    if (c[j].source_mode == static_cast<int>(m3p_bench::KidnapModeIndex())) return j;
  return 0;
}

void ThreadArgs(benchmark::internal::Benchmark* b) {
  b->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->MeasureProcessCPUTime();
}

// Algorithm 1 (GenerateInitialBelief) on six_corridor with the robot at the kidnap pose, sensing as
// RunRecovery does: lattice sampling with collision checks, the likelihood prefilter over every
// sample (parallel over samples) and the iterated-EKF GMM updates until the mode count converges.
// The first phase of every recovery and, in the authors' implementation, 13% of the time.
void BM_InitialBelief(benchmark::State& state) {
  const m3p::Executor& ex = m3p_bench::ExecutorFor(static_cast<int>(state.range(0)));
  const m3p::RecoveryWorld& w = World();
  const m3p::SenseFn sense = m3p_bench::KidnapSense();
  m3p::InitialBeliefResult r;
  for (auto _ : state) {
    r = m3p::GenerateInitialBelief(w.map(), m3p_bench::SixCorridor().robot_radius_m, w.sensor(), w.motion(),
                                   Config().gmm, Config().initial_belief, m3p_bench::Seed(), sense, ex);
    benchmark::DoNotOptimize(r);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["samples/s"] = Counter(n * static_cast<double>(r.samples), Counter::kIsRate);
  state.counters["samples"] = static_cast<double>(r.samples);
  state.counters["survivors"] = static_cast<double>(r.prefilter_survivors);
  state.counters["modes"] = static_cast<double>(r.belief.size());
  state.counters["iterations"] = r.iterations;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(r.samples));
}
BENCHMARK(BM_InitialBelief)->Apply(ThreadArgs)->Unit(benchmark::kMillisecond);

// Algorithm 4 (SelectTargets) for the 6 modes: neighbourhoods in the uniqueness graph and the
// edge-weight scores. Serial; cheap, listed so that a regression in it shows.
void BM_SelectTargets(benchmark::State& state) {
  const m3p::PlanningContext ctx = Context(m3p::Serial());
  for (auto _ : state) {
    std::vector<int> t = Planner().SelectTargets(KidnapBelief(), ctx);
    benchmark::DoNotOptimize(t.data());
    benchmark::ClobberMemory();
  }
  state.counters["selections/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["modes"] = static_cast<double>(KidnapBelief().size());
}
BENCHMARK(BM_SelectTargets)->Unit(benchmark::kMicrosecond);

// Nbm3pPlanner::GenerateCandidates for the 6-mode belief: one RRT* (iteration budget, exact capsule
// checks) + shortcut post-processing + control generation per mode, parallel over modes. With six
// equal tasks on 2 threads the ideal ratio is 2.
void BM_GenerateCandidates(benchmark::State& state) {
  const m3p::PlanningContext ctx = Context(m3p_bench::ExecutorFor(static_cast<int>(state.range(0))));
  const std::vector<int>& targets = KidnapTargets();
  std::size_t produced = 0;
  for (auto _ : state) {
    std::vector<m3p::CandidatePolicy> c = Planner().GenerateCandidates(KidnapBelief(), targets, ctx);
    produced = c.size();
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["candidates/s"] =
      Counter(static_cast<double>(state.iterations()) * static_cast<double>(produced), Counter::kIsRate);
  state.counters["candidates"] = static_cast<double>(produced);
}
BENCHMARK(BM_GenerateCandidates)->Apply(ThreadArgs)->Unit(benchmark::kMillisecond);

// RolloutMatrix: Algorithm 6 for every (candidate, hypothesis) pair of the first replan (6 x 6), each
// rollout a copy of the belief stepped with Predict/Observe/Update and collision checks until one mode
// is left or the policy ends. Parallel over pairs; the dominant phase of a replan (60% of the authors'
// time is policy evaluation).
void BM_RolloutMatrix(benchmark::State& state) {
  const m3p::PlanningContext ctx = Context(m3p_bench::ExecutorFor(static_cast<int>(state.range(0))));
  const std::vector<m3p::CandidatePolicy>& candidates = KidnapCandidates();
  const m3p::RolloutParams& params = Config().nbm3p.rollout;
  double steps = 0.0;
  std::size_t pairs = 0;
  for (auto _ : state) {
    std::vector<m3p::RolloutResult> r = m3p::RolloutMatrix(KidnapBelief(), candidates, ctx, params);
    pairs = r.size();
    steps = 0.0;
    for (const m3p::RolloutResult& x : r) steps += x.steps;
    benchmark::DoNotOptimize(r.data());
    benchmark::ClobberMemory();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["rollouts/s"] = Counter(n * static_cast<double>(pairs), Counter::kIsRate);
  state.counters["rollout-steps/s"] = Counter(n * steps, Counter::kIsRate);
  state.counters["rollouts"] = static_cast<double>(pairs);
  state.counters["steps"] = steps;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pairs));
}
BENCHMARK(BM_RolloutMatrix)->Apply(ThreadArgs)->Unit(benchmark::kMillisecond);

// One RolloutPolicy: the candidate planned from the mode at the true kidnap pose, rolled out under the
// hypothesis that this mode is the truth. The unit of work the rollout matrix parallelises.
void BM_RolloutPolicy(benchmark::State& state) {
  const std::vector<m3p::CandidatePolicy>& candidates = KidnapCandidates();
  if (candidates.empty()) {
    state.SkipWithError("no candidate policy for the kidnap belief");
    return;
  }
  const std::vector<m3p::Control>& controls = candidates[KidnapCandidateIndex()].controls;
  const m3p::Models models = World().models();
  const std::size_t hypothesis = m3p_bench::KidnapModeIndex();
  m3p::RolloutResult r;
  for (auto _ : state) {
    r = m3p::RolloutPolicy(KidnapBelief(), controls, hypothesis, models, Config().gmm, Config().nbm3p.rollout);
    benchmark::DoNotOptimize(r);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["rollouts/s"] = Counter(n, Counter::kIsRate);
  state.counters["rollout-steps/s"] = Counter(n * r.steps, Counter::kIsRate);
  state.counters["steps"] = r.steps;
  state.counters["policy_steps"] = static_cast<double>(controls.size());
}
BENCHMARK(BM_RolloutPolicy)->Unit(benchmark::kMicrosecond);

// PlanRrtStar for the mode at the kidnap pose to its Algorithm 4 target, with the stream key
// PlanCandidate uses (seed, kCandidate, replan 0, mode label): one OMPL RRT* with its iteration budget
// (and retries on failure), the unit of work of candidate generation.
void BM_PlanRrtStar(benchmark::State& state) {
  const std::size_t mode = m3p_bench::KidnapModeIndex();
  const m3p::Mode& m = KidnapBelief()[mode];
  const int target = KidnapTargets()[mode];
  if (target < 0) {
    state.SkipWithError("the kidnap-pose mode has no eligible target");
    return;
  }
  const m3p::Pose goal = World().graph().node(target);
  const std::uint64_t key =
      m3p::StreamKey(m3p_bench::Seed(), m3p::StreamPurpose::kCandidate, {0, static_cast<std::uint64_t>(m.label)});
  const m3p::RrtStarParams& params = Config().nbm3p.rrt;
  m3p::PlannedPath p;
  for (auto _ : state) {
    p = m3p::PlanRrtStar(World().map(), m3p_bench::SixCorridor().robot_radius_m, m.g.mean, goal, params, key);
    benchmark::DoNotOptimize(p);
  }
  state.counters["plans/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["solved"] = p.solved ? 1.0 : 0.0;
  state.counters["tree_size"] = p.tree_size;
  state.counters["attempts"] = p.attempts;
  state.counters["cost_m"] = p.cost;
}
BENCHMARK(BM_PlanRrtStar)->Unit(benchmark::kMillisecond);

// The RRT* path of the mode at the kidnap pose to its Algorithm 4 target (as BM_PlanRrtStar plans it),
// and the plan's validity rule; empty when the target is missing or RRT* fails.
struct KidnapRrtPath {
  m3p::PlannedPath path;
  m3p::PlanValidity validity;
};
const KidnapRrtPath& KidnapPath() {
  static const KidnapRrtPath p = [] {
    KidnapRrtPath out;
    const std::size_t mode = m3p_bench::KidnapModeIndex();
    const m3p::Mode& m = KidnapBelief()[mode];
    const int target = KidnapTargets()[mode];
    out.validity =
        m3p::MakePlanValidity(World().map(), m3p_bench::SixCorridor().robot_radius_m, m.g.mean, Config().nbm3p.rrt);
    if (target < 0) return out;
    const std::uint64_t key =
        m3p::StreamKey(m3p_bench::Seed(), m3p::StreamPurpose::kCandidate, {0, static_cast<std::uint64_t>(m.label)});
    out.path = m3p::PlanRrtStar(World().map(), m3p_bench::SixCorridor().robot_radius_m, m.g.mean,
                                World().graph().node(target), Config().nbm3p.rrt, key);
    return out;
  }();
  return p;
}

// CeresPathSmoother::Process on the kidnap-pose mode's RRT* path: the shortcut, densification
// (0.25 m), one Ceres problem (auto-diff residuals per point and per segment, sparse normal Cholesky,
// 1 thread, <= 50 iterations) and the validity check of every point and segment. The unit of work
// the "ceres" post-processor adds to each candidate. The clearance field is sampled once, outside
// the loop (as RunRecovery does once per episode).
void BM_CeresRefine(benchmark::State& state) {
  const KidnapRrtPath& in = KidnapPath();
  if (!in.path.solved) {
    state.SkipWithError("no RRT* path for the kidnap-pose mode");
    return;
  }
  const m3p::CeresPathSmoother smoother(World().map(), Config().ceres);
  m3p::ProcessedPath out;
  for (auto _ : state) {
    out = smoother.Process(in.path.waypoints, in.validity);
    benchmark::DoNotOptimize(out.waypoints.data());
    benchmark::ClobberMemory();
  }
  state.counters["refinements/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["points"] = out.stats.points;
  state.counters["iterations"] = out.stats.iterations;
  state.counters["rejected"] = out.stats.rejected ? 1.0 : 0.0;
  state.counters["length_before_m"] = out.stats.length_before_m;
  state.counters["length_after_m"] = out.stats.length_after_m;
  state.counters["clearance_before_m"] = out.stats.min_clearance_before_m;
  state.counters["clearance_after_m"] = out.stats.min_clearance_after_m;
}
BENCHMARK(BM_CeresRefine)->Unit(benchmark::kMillisecond);

// The clearance field of the Ceres smoother: CollisionMap::Clearance sampled every 0.1 m over the
// 30 m x 38 m world, once per episode.
void BM_CeresClearanceField(benchmark::State& state) {
  for (auto _ : state) {
    m3p::CeresPathSmoother smoother(World().map(), Config().ceres);
    benchmark::DoNotOptimize(&smoother);
  }
  state.counters["fields/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
}
BENCHMARK(BM_CeresClearanceField)->Unit(benchmark::kMillisecond);

// TrackPath on the refined kidnap-pose path: the tracking controller simulating the noise-free robot
// period by period (projection on the G1 reference, path-following law, saturation).
void BM_TrackPath(benchmark::State& state) {
  const KidnapRrtPath& in = KidnapPath();
  if (!in.path.solved) {
    state.SkipWithError("no RRT* path for the kidnap-pose mode");
    return;
  }
  const m3p::ProcessedPath refined =
      m3p::CeresPathSmoother(World().map(), Config().ceres).Process(in.path.waypoints, in.validity);
  const m3p::Pose start = KidnapBelief()[m3p_bench::KidnapModeIndex()].g.mean;
  m3p::TrackedControls t;
  for (auto _ : state) {
    t = m3p::TrackPath(start, refined.waypoints, World().motion(), Config().nbm3p.tracking, true);
    benchmark::DoNotOptimize(t.controls.data());
    benchmark::ClobberMemory();
  }
  state.counters["controls/s"] =
      Counter(static_cast<double>(state.iterations()) * static_cast<double>(t.controls.size()), Counter::kIsRate);
  state.counters["controls"] = static_cast<double>(t.controls.size());
  state.counters["end_error_m"] = t.end_error_m;
}
BENCHMARK(BM_TrackPath)->Unit(benchmark::kMicrosecond);

// The whole recovery (RunRecovery with a prebuilt RecoveryWorld): Algorithm 1, every replan and the
// simulated execution until one mode is left. The time per iteration includes the simulation;
// planning_compute_s (belief generation + replans, as the record reports it) is the number to compare
// with the authors' 130-175 s of recovery compute (ANCHORS.md).
void BM_RunRecovery(benchmark::State& state) {
  const m3p::Executor& ex = m3p_bench::ExecutorFor(static_cast<int>(state.range(0)));
  m3p::RecoveryRecord rec;
  double compute_s = 0.0, belief_s = 0.0;
  for (auto _ : state) {
    rec = m3p::RunRecovery(World(), Config(), m3p_bench::Seed(), ex);
    compute_s += rec.planning_compute_s;
    belief_s += rec.belief_generation_s;
    benchmark::DoNotOptimize(rec);
  }
  state.counters["planning_compute_s"] = Counter(compute_s, Counter::kAvgIterations);
  state.counters["belief_generation_s"] = Counter(belief_s, Counter::kAvgIterations);
  state.counters["steps"] = rec.steps;
  state.counters["replans"] = static_cast<double>(rec.replans.size());
  state.counters["correct"] = rec.correct ? 1.0 : 0.0;
  state.counters["executed-steps/s"] = Counter(static_cast<double>(state.iterations()) * rec.steps, Counter::kIsRate);
}
BENCHMARK(BM_RunRecovery)->Apply(ThreadArgs)->Unit(benchmark::kMillisecond);

}  // namespace
