// Particle-filter micro-benchmarks (core/m3p/belief/particle_filter.hpp) on six_corridor:
//   - BM_ParticleStep: the per-particle step, motion (eq. 10 sampled, collision check) + measurement
//     (the shared association rules, FitParticle) + weight (log-domain normalisation and N_eff), on
//     one noisy scan from the kidnap pose, one thread. Two particle sets: `global` (the uniform
//     initial set: most particles see nothing, a few see look-alike landmarks) and `kidnap` (a
//     cloud around the kidnap pose, every particle seeing its 3 landmarks: the converged filter's
//     cost). Anchor (ANCHORS.md): 175 ns per particle.
//   - BM_ParticleMotion / BM_ParticleLikelihood: the two halves of the step, for profiling.
//   - BM_VisibilityGridBuild / BM_FreeDiskGridBuild: the filter's two precomputed grids (once per filter).
//   - BM_ResampleCluster/N: systematic resampling (with roughening) plus the connected-component
//     clustering, at N = 1e3, 1e4, 1e5 particles, KLD off (the count stays N) and on; the complexity
//     fit (BigO, RMS) and the ns/particle counter give the slope.
//   - BM_ParticleUpdate1e5/threads:{1,2}: Predict + Update of 1e5 particles of the global set on a
//     TbbExecutor, real time (the 2-thread speed-up; target >= 1.9x).
// Every input is a function of the seed; the particle set is restored (outside the timed region)
// before each iteration, so every iteration does the same work.

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/sim/recovery.hpp"

namespace {

using benchmark::Counter;
using m3p_bench::Config;
using m3p_bench::World;

// One noisy scan from the kidnap pose (fixed stream).
const std::vector<m3p::LandmarkObservation>& KidnapScan() {
  static const std::vector<m3p::LandmarkObservation> z = [] {
    std::vector<m3p::LandmarkObservation> out;
    m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {300});
    World().sensor().ObserveNoisy(m3p_bench::KidnapPose(), rng, &out);
    return out;
  }();
  return z;
}

// The first control of a policy leaving the kidnap pose: drive ahead at full speed while turning a
// little, so that the control-dependent noise Q(u) is exercised.
m3p::Control StepControl() { return m3p::Control(0.5, 0.1); }

m3p::ParticleFilterParams FixedCountParams(std::size_t n) {
  m3p::ParticleFilterParams p = Config().particle_filter;
  p.initial_particles = p.min_particles = p.max_particles = n;
  p.lattice_initialization = false;  // exactly n particles (the lattice lays about n)
  p.resample_ess_fraction = 1e-12;   // never resample inside the timed step
  p.augmented = false;
  p.kld_sampling = false;
  return p;
}

m3p::ParticleFilter MakeFilter(const m3p::ParticleFilterParams& p) {
  return m3p::ParticleFilter(World().map(), World().motion(), World().sensor(), m3p_bench::SixCorridor().robot_radius_m,
                             p, m3p_bench::Seed());
}

// The particle set `which` (0: global, 1: kidnap cloud) of n particles with uniform weights.
struct ParticleSet {
  std::vector<m3p::Pose> poses;
  std::vector<double> log_weights;
};
ParticleSet MakeSet(int which, std::size_t n) {
  ParticleSet s;
  if (which == 0) {
    m3p::ParticleFilter pf = MakeFilter(FixedCountParams(n));
    pf.InitializeGlobal();
    s.poses = pf.poses();
  } else {
    m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {301});
    const m3p::Pose k = m3p_bench::KidnapPose();
    while (s.poses.size() < n) {
      const double x = k[0] + 0.1 * rng.Normal();
      const double y = k[1] + 0.1 * rng.Normal();
      const double th = k[2] + 0.05 * rng.Normal();
      if (World().map().IsDiskFree(m3p::Vec2(x, y), m3p_bench::SixCorridor().robot_radius_m))
        s.poses.emplace_back(x, y, m3p::WrapAngle(th));
    }
  }
  s.log_weights.assign(n, -std::log(static_cast<double>(n)));
  return s;
}

const char* SetName(int which) { return which == 0 ? "global" : "kidnap"; }

void SetParticleCounters(benchmark::State& state, double particles) {
  state.counters["particles/s"] = Counter(particles, Counter::kIsRate);
  state.counters["ns/particle"] = Counter(particles * 1e-9, Counter::kIsRate | Counter::kInvert);
  state.SetItemsProcessed(static_cast<std::int64_t>(particles));
}

// pf.likelihood: 0 exact (the occlusion rule per particle), 1 grid (the default; the same weights),
// 2 fast (grid and the pair cost linearised at the observations: other weights).
const char* LikelihoodName(int which) { return which == 0 ? "exact" : which == 1 ? "grid" : "fast"; }
m3p::ParticleLikelihoodKind LikelihoodKind(int which) {
  return which == 0 ? m3p::ParticleLikelihoodKind::kExact
                    : which == 1 ? m3p::ParticleLikelihoodKind::kGrid : m3p::ParticleLikelihoodKind::kFast;
}

void BM_ParticleStep(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const int variant = static_cast<int>(state.range(1));
  constexpr std::size_t kN = 10000;
  const ParticleSet set = MakeSet(which, kN);
  m3p::ParticleFilterParams params = FixedCountParams(kN);
  params.likelihood = LikelihoodKind(variant);
  m3p::ParticleFilter pf = MakeFilter(params);
  const m3p::Control u = StepControl();
  double matched_weight = 0.0;
  // One step outside the timed loop: the motion update builds its free-disk grid and the grid
  // likelihoods their visibility grid there (once-per-filter costs: BM_FreeDiskGridBuild,
  // BM_VisibilityGridBuild), and every likelihood starts from the same motion stream.
  pf.SetParticles(set.poses, set.log_weights);
  pf.Predict(u);
  pf.Update(KidnapScan(), Config().gmm.measurement);
  for (auto _ : state) {
    state.PauseTiming();
    pf.SetParticles(set.poses, set.log_weights);
    state.ResumeTiming();
    pf.Predict(u);
    const m3p::ParticleUpdateStats st = pf.Update(KidnapScan(), Config().gmm.measurement);
    benchmark::DoNotOptimize(st);
    matched_weight = st.effective_sample_size;
  }
  state.SetLabel(std::string(SetName(which)) + " " + LikelihoodName(variant));
  SetParticleCounters(state, static_cast<double>(state.iterations()) * kN);
  state.counters["ess"] = matched_weight;
  state.counters["observations"] = static_cast<double>(KidnapScan().size());
}
BENCHMARK(BM_ParticleStep)
    ->ArgNames({"set", "likelihood"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMicrosecond);

void BM_ParticleMotion(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  constexpr std::size_t kN = 10000;
  const ParticleSet set = MakeSet(which, kN);
  m3p::ParticleFilter pf = MakeFilter(FixedCountParams(kN));
  const m3p::Control u = StepControl();
  pf.SetParticles(set.poses, set.log_weights);
  pf.Predict(u);  // builds the free-disk grid outside the timed loop
  for (auto _ : state) {
    state.PauseTiming();
    pf.SetParticles(set.poses, set.log_weights);
    state.ResumeTiming();
    pf.Predict(u);
    benchmark::ClobberMemory();
  }
  state.SetLabel(SetName(which));
  SetParticleCounters(state, static_cast<double>(state.iterations()) * kN);
}
BENCHMARK(BM_ParticleMotion)->ArgName("set")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// The likelihood alone (ParticleLikelihood::Fit per particle, no weight bookkeeping).
void BM_ParticleLikelihood(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  const int variant = static_cast<int>(state.range(1));
  constexpr std::size_t kN = 10000;
  const ParticleSet set = MakeSet(which, kN);
  const m3p::ParticleLikelihood exact(World().sensor(), Config().gmm.measurement, Config().particle_filter.kernel);
  const m3p::VisibilityGrid grid = World().sensor().BuildVisibilityGrid(exact.margins().position_m,
                                                                        Config().particle_filter.grid_cell_m);
  m3p::ParticleLikelihood likelihood(World().sensor(), Config().gmm.measurement, Config().particle_filter.kernel,
                                     variant != 0 ? &grid : nullptr);
  if (variant == 2) likelihood.LinearizeAt(KidnapScan());
  double matched = 0.0;
  for (auto _ : state) {
    double sum = 0.0;
    for (const m3p::Pose& x : set.poses) {
      const m3p::MeasurementFit fit = likelihood.Fit(KidnapScan(), x);
      sum += fit.mahalanobis_sq;
      matched += fit.n_matched;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetLabel(std::string(SetName(which)) + " " + LikelihoodName(variant));
  SetParticleCounters(state, static_cast<double>(state.iterations()) * kN);
  state.counters["matched/particle"] = Counter(matched / kN, Counter::kAvgIterations);
}
BENCHMARK(BM_ParticleLikelihood)
    ->ArgNames({"set", "likelihood"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}})
    ->Unit(benchmark::kMicrosecond);

// Building the floor kernel's visibility grid for six_corridor (once per filter with pf.likelihood =
// grid), on one thread.
void BM_VisibilityGridBuild(benchmark::State& state) {
  const m3p::ParticleLikelihood exact(World().sensor(), Config().gmm.measurement, Config().particle_filter.kernel);
  std::size_t entries = 0, bytes = 0;
  for (auto _ : state) {
    const m3p::VisibilityGrid grid =
        World().sensor().BuildVisibilityGrid(exact.margins().position_m, Config().particle_filter.grid_cell_m);
    entries = grid.entries();
    bytes = grid.bytes();
    benchmark::DoNotOptimize(entries);
  }
  state.counters["entries"] = static_cast<double>(entries);
  state.counters["MiB"] = static_cast<double>(bytes) / (1 << 20);
}
BENCHMARK(BM_VisibilityGridBuild)->Unit(benchmark::kMillisecond);

// Building the motion update's free-disk grid for six_corridor's robot (once per filter), one thread.
void BM_FreeDiskGridBuild(benchmark::State& state) {
  std::size_t cells = 0, free = 0;
  for (auto _ : state) {
    const m3p::FreeDiskGrid grid =
        World().map().BuildFreeDiskGrid(m3p_bench::SixCorridor().robot_radius_m, Config().particle_filter.grid_cell_m);
    cells = grid.cells();
    free = grid.free_cells();
    benchmark::DoNotOptimize(free);
  }
  state.counters["cells"] = static_cast<double>(cells);
  state.counters["free_cells"] = static_cast<double>(free);
}
BENCHMARK(BM_FreeDiskGridBuild)->Unit(benchmark::kMillisecond);

// Resampling (systematic comb, roughening, KLD when on) + clustering of a set of six clouds around
// the six corridor hypotheses of the kidnap pose with uneven weights (N_eff well below N).
void BM_ResampleCluster(benchmark::State& state) {
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  const bool kld = state.range(1) != 0;
  const m3p::GaussianMixture& modes = m3p_bench::KidnapBelief();
  ParticleSet set;
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {302});
  for (std::size_t i = 0; i < n; ++i) {
    const m3p::Pose& c = modes[i % modes.size()].g.mean;
    const double x = c[0] + 0.1 * rng.Normal();
    const double y = c[1] + 0.1 * rng.Normal();
    const double th = c[2] + 0.05 * rng.Normal();
    set.poses.emplace_back(x, y, m3p::WrapAngle(th));
    set.log_weights.push_back(2.0 * rng.Normal());
  }
  m3p::ParticleFilterParams p = FixedCountParams(n);
  p.kld_sampling = kld;
  p.min_particles = 1;
  p.max_particles = n;
  m3p::ParticleFilter pf = MakeFilter(p);
  std::size_t after = 0, clusters = 0;
  for (auto _ : state) {
    state.PauseTiming();
    pf.SetParticles(set.poses, set.log_weights);
    state.ResumeTiming();
    after = pf.Resample();
    clusters = pf.Clusters().size();
    benchmark::DoNotOptimize(clusters);
  }
  SetParticleCounters(state, static_cast<double>(state.iterations()) * static_cast<double>(n));
  state.counters["particles_after"] = static_cast<double>(after);
  state.counters["clusters"] = static_cast<double>(clusters);
  state.SetComplexityN(static_cast<std::int64_t>(n));
}
BENCHMARK(BM_ResampleCluster)
    ->ArgNames({"n", "kld"})
    ->ArgsProduct({{1000, 10000, 100000}, {0}})
    ->Complexity(benchmark::oN)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ResampleCluster)
    ->ArgNames({"n", "kld"})
    ->ArgsProduct({{1000, 10000, 100000}, {1}})
    ->Complexity(benchmark::oN)
    ->Unit(benchmark::kMicrosecond);

void BM_ParticleUpdate1e5(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  constexpr std::size_t kN = 100000;
  const ParticleSet set = MakeSet(0, kN);
  m3p::ParticleFilter pf = MakeFilter(FixedCountParams(kN));
  const m3p::Executor& ex = m3p_bench::ExecutorFor(threads);
  const m3p::Control u = StepControl();
  // The filter's grids built outside the timed loop (once-per-filter costs).
  pf.SetParticles(set.poses, set.log_weights);
  pf.Predict(u, ex);
  pf.Update(KidnapScan(), Config().gmm.measurement, ex);
  for (auto _ : state) {
    state.PauseTiming();
    pf.SetParticles(set.poses, set.log_weights);
    state.ResumeTiming();
    pf.Predict(u, ex);
    const m3p::ParticleUpdateStats st = pf.Update(KidnapScan(), Config().gmm.measurement, ex);
    benchmark::DoNotOptimize(st);
  }
  SetParticleCounters(state, static_cast<double>(state.iterations()) * kN);
}
BENCHMARK(BM_ParticleUpdate1e5)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
