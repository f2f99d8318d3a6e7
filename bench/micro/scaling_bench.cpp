// Scaling micro-benchmarks: one NBM3P replan against the number of modes, on the generated
// look-alike worlds rooms:K (profiles/SCENARIOS.md) where a kidnapping leaves K modes, and the
// pipelined candidates + rollouts of the paper's world for the thread speed-up.
//
// Inputs per K are built once, outside the timed loops: the scenario, its RecoveryWorld (seed 1),
// Algorithm 1's belief at the kidnap pose and Algorithm 4's targets. The replan configuration is the
// scaling preset: rollout.model = fast, rrt.backend = native, gmm.delta_w = 1e-4 (K equal modes weigh
// 1/K, below the default 1% once K > 100). Rows:
//   BM_RoomsReplan/modes:K/threads:T        targets + PlanAndChoose (candidates and rollouts pipelined)
//   BM_RoomsCandidates/modes:K              GenerateCandidates alone, serial
//   BM_RoomsRolloutsFast/modes:K            RolloutMatrix with the fast model on those candidates, serial
//   BM_RoomsRolloutsExact/modes:K           ... with the exact model (K <= 32: it is modes^3)
//   BM_RoomsInitialBelief/modes:K/threads:T Algorithm 1 at the kidnap pose
//   BM_SixCorridorPipeline/threads:T        PlanAndChoose of the paper's first replan, default planner
//   BM_RecoveryScheduleModel                the replans of real recoveries (six_corridor, paper pose,
//                                           seeds 1-3, default planner): every RRT* job and rollout timed
//                                           serially, then greedy schedules of those tasks on P workers
//                                           (a model of the pipeline on an idle P-core machine)
// Counters report the work: candidates, rollouts (pairs), rollout-steps, and for the replan rows the
// compute of the candidate and rollout tasks summed over threads (work) and the critical path (span).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "bench_support.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace {

using benchmark::Counter;

m3p::PlannerConfig ScalingConfig() {
  m3p::PlannerConfig c;
  c.gmm.delta_w = 1e-4;
  c.nbm3p.rollout.model = "fast";
  c.nbm3p.rrt.backend = "native";
  return c;
}

// Everything one rooms:K replan needs, built once per K.
struct RoomsCase {
  m3p::Scenario scenario;
  m3p::PlannerConfig config = ScalingConfig();
  std::unique_ptr<m3p::RecoveryWorld> world;
  m3p::GaussianMixture belief;
  std::vector<int> targets;
  std::vector<m3p::CandidatePolicy> candidates;  // serial GenerateCandidates, for the rollout rows
  std::unique_ptr<m3p::Nbm3pPlanner> planner;

  m3p::PlanningContext Context(const m3p::Executor& ex) const {
    m3p::PlanningContext ctx;
    ctx.models = world->models();
    ctx.graph = &world->graph();
    ctx.gmm = &config.gmm;
    ctx.executor = &ex;
    ctx.seed = m3p_bench::Seed();
    ctx.replan_index = 0;
    return ctx;
  }
  m3p::SenseFn Sense() const {
    return [this](int it, std::vector<m3p::LandmarkObservation>* z) {
      m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(it)});
      world->sensor().ObserveNoisy(*scenario.kidnap, rng, z);
    };
  }
};

const RoomsCase& Rooms(int k) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<RoomsCase>> cases;
  const std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<RoomsCase>& c = cases[k];
  if (!c) {
    c = std::make_unique<RoomsCase>();
    c->scenario = m3p::LoadScenario("rooms:" + std::to_string(k));
    c->world = std::make_unique<m3p::RecoveryWorld>(c->scenario, c->config, m3p_bench::Seed());
    c->belief =
        m3p::GenerateInitialBelief(c->world->map(), c->scenario.robot_radius_m, c->world->sensor(), c->world->motion(),
                                   c->config.gmm, c->config.initial_belief, m3p_bench::Seed(), c->Sense())
            .belief;
    c->planner = std::make_unique<m3p::Nbm3pPlanner>(c->config.nbm3p);
    c->targets = c->planner->SelectTargets(c->belief, c->Context(m3p::Serial()));
    c->candidates = c->planner->GenerateCandidates(c->belief, c->targets, c->Context(m3p::Serial()));
  }
  return *c;
}

void ModesThreads(benchmark::internal::Benchmark* b) {
  b->ArgNames({"modes", "threads"});
  for (int k : {8, 16, 32, 64, 128, 256})
    for (int t : {1, 2}) b->Args({k, t});
  b->UseRealTime()->MeasureProcessCPUTime();
}

void Modes(benchmark::internal::Benchmark* b, int max_k) {
  b->ArgName("modes");
  for (int k : {8, 16, 32, 64, 128, 256})
    if (k <= max_k) b->Arg(k);
}

// One replan: Algorithm 4's targets, then PlanAndChoose (RRT* candidates and fast rollouts in one
// pipeline, no barrier). The targets: <= 0.25 s at 64 modes and <= 1 s at 256 at 2 threads,
// growing at most as modes^2.
void BM_RoomsReplan(benchmark::State& state) {
  const RoomsCase& c = Rooms(static_cast<int>(state.range(0)));
  const m3p::PlanningContext ctx = c.Context(m3p_bench::ExecutorFor(static_cast<int>(state.range(1))));
  double work_c = 0.0, work_r = 0.0, span = 0.0, steps = 0.0;
  std::size_t candidates = 0, pairs = 0;
  for (auto _ : state) {
    const std::vector<int> targets = c.planner->SelectTargets(c.belief, ctx);
    const m3p::PlanResult r = c.planner->PlanAndChoose(c.belief, targets, ctx);
    work_c += r.candidates_work_s;
    work_r += r.rollouts_work_s;
    span += r.span_s;
    candidates = r.candidates.size();
    pairs = r.choice.rollouts.size();
    steps = 0.0;
    for (const m3p::RolloutResult& x : r.choice.rollouts) steps += x.steps;
    benchmark::DoNotOptimize(r.choice.best);
  }
  state.counters["modes"] = static_cast<double>(c.belief.size());
  state.counters["candidates"] = static_cast<double>(candidates);
  state.counters["rollouts"] = static_cast<double>(pairs);
  state.counters["rollout_steps"] = steps;
  state.counters["candidates_work_s"] = Counter(work_c, Counter::kAvgIterations);
  state.counters["rollouts_work_s"] = Counter(work_r, Counter::kAvgIterations);
  state.counters["span_s"] = Counter(span, Counter::kAvgIterations);
  state.counters["rollouts/s"] = Counter(static_cast<double>(state.iterations() * pairs), Counter::kIsRate);
}
BENCHMARK(BM_RoomsReplan)->Apply(ModesThreads)->Unit(benchmark::kMillisecond);

// Candidate generation alone (native RRT*, post-processing, controls), serial.
void BM_RoomsCandidates(benchmark::State& state) {
  const RoomsCase& c = Rooms(static_cast<int>(state.range(0)));
  const m3p::PlanningContext ctx = c.Context(m3p::Serial());
  std::size_t produced = 0;
  for (auto _ : state) {
    const std::vector<m3p::CandidatePolicy> out = c.planner->GenerateCandidates(c.belief, c.targets, ctx);
    produced = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["modes"] = static_cast<double>(c.belief.size());
  state.counters["candidates"] = static_cast<double>(produced);
  state.counters["plans/s"] = Counter(static_cast<double>(state.iterations() * c.belief.size()), Counter::kIsRate);
}
BENCHMARK(BM_RoomsCandidates)
    ->Apply([](benchmark::internal::Benchmark* b) { Modes(b, 256); })
    ->Unit(benchmark::kMillisecond);

void RolloutRow(benchmark::State& state, const char* model) {
  const RoomsCase& c = Rooms(static_cast<int>(state.range(0)));
  const m3p::PlanningContext ctx = c.Context(m3p::Serial());
  m3p::RolloutParams params = c.config.nbm3p.rollout;
  params.model = model;
  double steps = 0.0;
  std::size_t pairs = 0;
  for (auto _ : state) {
    const std::vector<m3p::RolloutResult> r = m3p::RolloutMatrix(c.belief, c.candidates, ctx, params);
    pairs = r.size();
    steps = 0.0;
    for (const m3p::RolloutResult& x : r) steps += x.steps;
    benchmark::DoNotOptimize(r.data());
  }
  state.counters["modes"] = static_cast<double>(c.belief.size());
  state.counters["rollouts"] = static_cast<double>(pairs);
  state.counters["rollout_steps"] = steps;
  state.counters["rollouts/s"] = Counter(static_cast<double>(state.iterations() * pairs), Counter::kIsRate);
  state.counters["rollout-steps/s"] = Counter(static_cast<double>(state.iterations()) * steps, Counter::kIsRate);
}

// The rollout matrix of the first replan with the fast model (modes x steps per candidate).
void BM_RoomsRolloutsFast(benchmark::State& state) { RolloutRow(state, "fast"); }
BENCHMARK(BM_RoomsRolloutsFast)
    ->Apply([](benchmark::internal::Benchmark* b) { Modes(b, 256); })
    ->Unit(benchmark::kMillisecond);

// The same matrix with the exact model, the reference (modes^2 x steps per candidate).
void BM_RoomsRolloutsExact(benchmark::State& state) { RolloutRow(state, "exact"); }
BENCHMARK(BM_RoomsRolloutsExact)
    ->Apply([](benchmark::internal::Benchmark* b) { Modes(b, 32); })
    ->Unit(benchmark::kMillisecond);

// Algorithm 1 at the kidnap pose of rooms:K (lattice, prefilter in parallel, iterated EKF updates).
void BM_RoomsInitialBelief(benchmark::State& state) {
  const RoomsCase& c = Rooms(static_cast<int>(state.range(0)));
  const m3p::Executor& ex = m3p_bench::ExecutorFor(static_cast<int>(state.range(1)));
  const m3p::SenseFn sense = c.Sense();
  m3p::InitialBeliefResult r;
  for (auto _ : state) {
    r = m3p::GenerateInitialBelief(c.world->map(), c.scenario.robot_radius_m, c.world->sensor(), c.world->motion(),
                                   c.config.gmm, c.config.initial_belief, m3p_bench::Seed(), sense, ex);
    benchmark::DoNotOptimize(r.belief.size());
  }
  state.counters["samples"] = static_cast<double>(r.samples);
  state.counters["survivors"] = static_cast<double>(r.prefilter_survivors);
  state.counters["modes"] = static_cast<double>(r.belief.size());
  state.counters["samples/s"] = Counter(static_cast<double>(state.iterations() * r.samples), Counter::kIsRate);
}
BENCHMARK(BM_RoomsInitialBelief)->Apply(ModesThreads)->Unit(benchmark::kMillisecond);

// The paper's first replan (six_corridor, 6 modes, the default planner: OMPL RRT*, exact rollouts):
// candidates and rollouts pipelined. With the barrier between the phases the 2-thread speed-up of
// this step was 1.59-1.76x in real recoveries (issue 9); the ideal is 2.
void BM_SixCorridorPipeline(benchmark::State& state) {
  const m3p::Executor& ex = m3p_bench::ExecutorFor(static_cast<int>(state.range(0)));
  static const m3p::Nbm3pPlanner planner(m3p_bench::Config().nbm3p);
  m3p::PlanningContext ctx;
  ctx.models = m3p_bench::World().models();
  ctx.graph = &m3p_bench::World().graph();
  ctx.gmm = &m3p_bench::Config().gmm;
  ctx.executor = &ex;
  ctx.seed = m3p_bench::Seed();
  const std::vector<int> targets = planner.SelectTargets(m3p_bench::KidnapBelief(), ctx);
  double span = 0.0, work = 0.0;
  for (auto _ : state) {
    const m3p::PlanResult r = planner.PlanAndChoose(m3p_bench::KidnapBelief(), targets, ctx);
    span += r.span_s;
    work += r.candidates_work_s + r.rollouts_work_s;
    benchmark::DoNotOptimize(r.choice.best);
  }
  state.counters["work_s"] = Counter(work, Counter::kAvgIterations);
  state.counters["span_s"] = Counter(span, Counter::kAvgIterations);
}
BENCHMARK(BM_SixCorridorPipeline)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

// --- A schedule model of the pipeline (BM_RecoveryScheduleModel) ---

// One pipeline item: its RRT* job's seconds and its rollouts' seconds.
struct TimedItem {
  double first_s = 0.0;
  std::vector<double> tasks_s;
};

// The makespan of a greedy schedule of one replan's pipeline on `workers` workers: the items' first
// stages are ready at once, in order; when one finishes its tasks are ready at the front (the
// finishing worker takes them, as a tbb::task_group's owner does); an idle worker takes the front.
double GreedyMakespan(const std::vector<TimedItem>& items, int workers) {
  std::deque<std::pair<std::size_t, int>> ready;  // (item, task; -1: the first stage)
  for (std::size_t j = 0; j < items.size(); ++j) ready.emplace_back(j, -1);
  using Running = std::pair<double, std::pair<std::size_t, int>>;
  std::priority_queue<Running, std::vector<Running>, std::greater<>> running;
  double now = 0.0, end = 0.0;
  int idle = workers;
  while (!ready.empty() || !running.empty()) {
    while (idle > 0 && !ready.empty()) {
      const auto [j, t] = ready.front();
      ready.pop_front();
      running.push({now + (t < 0 ? items[j].first_s : items[j].tasks_s[t]), {j, t}});
      --idle;
    }
    const Running done = running.top();
    running.pop();
    now = done.first;
    end = std::max(end, now);
    ++idle;
    const auto [j, t] = done.second;
    if (t < 0)
      for (int k = static_cast<int>(items[j].tasks_s.size()) - 1; k >= 0; --k) ready.emplace_front(j, k);
  }
  return end;
}

// Records each NBM3P replan's belief and context of a recovery.
struct ReplanInputs final : m3p::EpisodeObserver {
  struct Replan {
    m3p::GaussianMixture belief;
    std::vector<int> targets;
    int replan_index = 0;
    int targets_per_mode = 1;
  };
  std::vector<Replan> replans;
  int calls = 0;  // every replan counts in the RRT* stream key (ctx.replan_index)
  void OnReplan(const m3p::GaussianMixture& b, const std::vector<int>& targets,
                const std::vector<m3p::CandidatePolicy>& c, const m3p::PolicyChoice&,
                const m3p::ReplanRecord& r) override {
    if (r.kind == "nbm3p" && !c.empty()) replans.push_back({b, targets, calls, r.targets_per_mode});
    ++calls;
  }
};

// The replans of the recoveries of seeds 1-3 at the paper's pose with the default planner (what the
// issue's 2-thread target is about): each replan's jobs (CandidateJobs) timed serially, RRT* then
// each exact rollout, as PlanAndChoose runs them. Counters: work, span (the longest RRT* plus its
// longest rollout, per replan, summed), and the greedy makespan and speed-up at 2, 4 and 16 workers.
// The task times come from one serial run (on a busy machine they are inflated, not their ratios);
// the model leaves out scheduling overhead and memory contention, so it is an upper bound of the
// speed-up an idle machine would show, and Graham's bound S + (W - S) / P a lower one.
void BM_RecoveryScheduleModel(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const m3p::PlannerConfig config;  // the defaults: OMPL RRT*, exact rollouts, m3p's rules
  const m3p::Scenario scenario = m3p::LoadScenario("six_corridor");
  const m3p::Nbm3pPlanner planner(config.nbm3p);
  double work = 0.0, span = 0.0, t2 = 0.0, t4 = 0.0, t16 = 0.0;
  int replans = 0, jobs_total = 0;
  for (auto _ : state) {
    work = span = t2 = t4 = t16 = 0.0;
    replans = jobs_total = 0;
    for (std::uint64_t seed : {1, 2, 3}) {
      const m3p::RecoveryWorld world(scenario, config, seed);
      ReplanInputs inputs;
      (void)m3p::RunRecovery(world, config, seed, m3p::Serial(), &inputs);
      for (const ReplanInputs::Replan& rp : inputs.replans) {
        m3p::PlanningContext ctx;
        ctx.models = world.models();
        ctx.graph = &world.graph();
        ctx.gmm = &config.gmm;
        ctx.executor = &m3p::Serial();
        ctx.seed = seed;
        ctx.replan_index = rp.replan_index;
        ctx.targets_per_mode = rp.targets_per_mode > 1 ? rp.targets_per_mode : 0;
        const std::vector<m3p::CandidateJob> jobs = m3p::CandidateJobs(rp.belief, rp.targets, ctx, config.nbm3p);
        std::vector<TimedItem> items(jobs.size());
        double replan_span = 0.0;
        for (std::size_t k = 0; k < jobs.size(); ++k) {
          m3p::CandidatePolicy c;
          const Clock::time_point a = Clock::now();
          const bool ok = m3p::PlanCandidate(rp.belief, jobs[k].mode, jobs[k].target_node, ctx, config.nbm3p, &c,
                                             jobs[k].target_rank, jobs[k].variant);
          items[k].first_s = std::chrono::duration<double>(Clock::now() - a).count();
          double longest = 0.0;
          for (std::size_t i = 0; ok && i < rp.belief.size(); ++i) {
            const Clock::time_point b = Clock::now();
            benchmark::DoNotOptimize(
                m3p::RolloutPolicy(rp.belief, c.controls, i, ctx.models, config.gmm, config.nbm3p.rollout));
            items[k].tasks_s.push_back(std::chrono::duration<double>(Clock::now() - b).count());
            longest = std::max(longest, items[k].tasks_s.back());
          }
          work += items[k].first_s;
          for (double t : items[k].tasks_s) work += t;
          replan_span = std::max(replan_span, items[k].first_s + longest);
        }
        span += replan_span;
        t2 += GreedyMakespan(items, 2);
        t4 += GreedyMakespan(items, 4);
        t16 += GreedyMakespan(items, 16);
        ++replans;
        jobs_total += static_cast<int>(jobs.size());
      }
    }
  }
  state.counters["replans"] = replans;
  state.counters["jobs"] = jobs_total;
  state.counters["work_s"] = work;
  state.counters["span_s"] = span;
  state.counters["speedup_2"] = work / t2;
  state.counters["speedup_4"] = work / t4;
  state.counters["speedup_16"] = work / t16;
  state.counters["graham_2"] = work / (span + (work - span) / 2);
  state.counters["graham_16"] = work / (span + (work - span) / 16);
}
BENCHMARK(BM_RecoveryScheduleModel)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
