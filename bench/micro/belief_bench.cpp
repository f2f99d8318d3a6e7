// Belief and world-query micro-benchmarks: the multi-modal update of the 6-mode belief, the sensor's
// visibility queries and the collision queries that dominate every rollout and RRT* run (the authors'
// profile puts 74% of their samples in collision checks, mostly line of sight).

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/sim/recovery.hpp"

#include "bench_support.hpp"

namespace {

using benchmark::Counter;
using m3p_bench::World;

constexpr std::size_t kQueries = 4096;  // power of two: the index wraps with a mask

// kQueries collision-free robot poses drawn uniformly over the bounds (fixed stream): where Algorithm 1's
// lattice samples, roadmap nodes and hypothesised robots stand.
const std::vector<m3p::Pose>& RandomFreePoses() {
  static const std::vector<m3p::Pose> poses = [] {
    const m3p::CollisionMap& map = World().map();
    const double r = m3p_bench::SixCorridor().robot_radius_m;
    m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {200});
    std::vector<m3p::Pose> out;
    while (out.size() < kQueries) {
      const double x = rng.Uniform(map.bounds().x_min, map.bounds().x_max);  // one draw per statement
      const double y = rng.Uniform(map.bounds().y_min, map.bounds().y_max);
      const m3p::Pose p(x, y, rng.Uniform(-m3p::kPi, m3p::kPi));
      if (map.IsDiskFree(m3p::Position(p), r)) out.push_back(p);
    }
    return out;
  }();
  return poses;
}

// kQueries points uniform over the bounds, free or not (a collision query does not know in advance).
std::vector<m3p::Vec2> RandomPoints(std::uint64_t stream) {
  std::vector<m3p::Vec2> points;
  points.reserve(kQueries);
  const m3p::CollisionMap& map = World().map();
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {stream});
  for (std::size_t i = 0; i < kQueries; ++i)
    points.emplace_back(rng.Uniform(map.bounds().x_min, map.bounds().x_max),
                        rng.Uniform(map.bounds().y_min, map.bounds().y_max));
  return points;
}

// GaussianMixture::Update of the 6-mode belief Algorithm 1 leaves at the kidnap pose (the six corridor
// hypotheses) with one noisy scan from the true pose: per mode visibility prediction, association and
// EKF update, then the weight update of eq. 2-3, Algorithm 2's duration factor, pruning and merging.
// This is the work of one executed step, and of each step of each of the candidates x modes rollouts.
// Each call starts from the same belief (a copy-assignment that reuses the vector's storage).
void BM_GmmUpdateSixModes(benchmark::State& state) {
  const m3p::LandmarkSensor& sensor = World().sensor();
  const m3p::GmmParams& gmm = m3p_bench::Config().gmm;
  const double dt = World().motion().params().dt_s;
  const m3p::GaussianMixture& proto = m3p_bench::KidnapBelief();
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {201});
  std::vector<m3p::LandmarkObservation> z;
  sensor.ObserveNoisy(m3p_bench::KidnapPose(), rng, &z);
  m3p::GaussianMixture b = proto;
  m3p::GmmUpdateStats stats;
  for (auto _ : state) {
    b = proto;
    stats = b.Update(sensor, z, gmm, dt);
    benchmark::DoNotOptimize(stats);
    benchmark::ClobberMemory();
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["updates/s"] = Counter(n, Counter::kIsRate);
  state.counters["mode-updates/s"] = Counter(n * static_cast<double>(proto.size()), Counter::kIsRate);
  state.counters["modes"] = static_cast<double>(proto.size());
  state.counters["modes_after"] = stats.modes_after;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(proto.size()));
}
BENCHMARK(BM_GmmUpdateSixModes);

// LandmarkSensor::PredictVisible per call on random free poses: the margin-aware visibility a mode
// needs before association (range/FOV tests, then line of sight against each landmark's occluders).
// Arg = position margin in cm: 5 is the smallest margin (a converged mode), 50 the largest (a fresh
// Algorithm 1 mode); the heading margin is the smallest one, 0.02 rad.
void BM_PredictVisible(benchmark::State& state) {
  const m3p::LandmarkSensor& sensor = World().sensor();
  const std::vector<m3p::Pose>& poses = RandomFreePoses();
  const double margin_m = static_cast<double>(state.range(0)) / 100.0;
  const double margin_rad = m3p_bench::Config().gmm.measurement.margin_min_rad;
  std::vector<m3p::PredictedLandmark> out;
  std::size_t i = 0;
  double predicted = 0.0;
  for (auto _ : state) {
    sensor.PredictVisible(poses[i], margin_m, margin_rad, &out);
    predicted += static_cast<double>(out.size());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    i = (i + 1) & (kQueries - 1);
  }
  state.counters["calls/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["predicted/call"] = Counter(predicted, Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PredictVisible)->ArgName("margin_cm")->Arg(5)->Arg(50);

// LandmarkSensor::Observe per call on random free poses: exact visibility and the noise-free
// measurement of each visible landmark, i.e. the hypothesised observation of every rollout step.
void BM_Observe(benchmark::State& state) {
  const m3p::LandmarkSensor& sensor = World().sensor();
  const std::vector<m3p::Pose>& poses = RandomFreePoses();
  std::vector<m3p::LandmarkObservation> out;
  std::size_t i = 0;
  double seen = 0.0;
  for (auto _ : state) {
    sensor.Observe(poses[i], &out);
    seen += static_cast<double>(out.size());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
    i = (i + 1) & (kQueries - 1);
  }
  state.counters["calls/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["landmarks/s"] = Counter(seen, Counter::kIsRate);
  state.counters["landmarks/call"] = Counter(seen, Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Observe);

// CollisionMap::IsDiskFree per call at uniform random points with the robot radius (0.46 m): the
// state check of every rollout step (hypothesised robot and each surviving mode), of Algorithm 1's
// lattice and of RRT*'s states.
void BM_IsDiskFree(benchmark::State& state) {
  const m3p::CollisionMap& map = World().map();
  const std::vector<m3p::Vec2> points = RandomPoints(202);
  const double r = m3p_bench::SixCorridor().robot_radius_m;
  std::size_t i = 0;
  double free = 0.0;
  for (auto _ : state) {
    const bool f = map.IsDiskFree(points[i], r);
    benchmark::DoNotOptimize(f);
    free += f ? 1.0 : 0.0;
    i = (i + 1) & (kQueries - 1);
  }
  state.counters["checks/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["free_fraction"] = Counter(free, Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_IsDiskFree);

// CollisionMap::IsCapsuleFree per call: RRT*'s exact motion check. Segments start at uniform random
// points, point in a uniform direction and are up to the RRT* range long (3 m); the radius is the
// planning radius (robot 0.46 m + clearance 0.15 m).
void BM_IsCapsuleFree(benchmark::State& state) {
  const m3p::CollisionMap& map = World().map();
  const std::vector<m3p::Vec2> a = RandomPoints(203);
  std::vector<m3p::Vec2> b(kQueries);
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {204});
  const double range = m3p_bench::Config().nbm3p.rrt.range_m;
  for (std::size_t i = 0; i < kQueries; ++i) {
    const double len = rng.Uniform(0.0, range), ang = rng.Uniform(-m3p::kPi, m3p::kPi);
    b[i] = a[i] + len * m3p::Vec2(std::cos(ang), std::sin(ang));
  }
  const double r = m3p_bench::SixCorridor().robot_radius_m + m3p_bench::Config().nbm3p.rrt.clearance_m;
  std::size_t i = 0;
  double free = 0.0;
  for (auto _ : state) {
    const bool f = map.IsCapsuleFree(a[i], b[i], r);
    benchmark::DoNotOptimize(f);
    free += f ? 1.0 : 0.0;
    i = (i + 1) & (kQueries - 1);
  }
  state.counters["checks/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.counters["free_fraction"] = Counter(free, Counter::kAvgIterations);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_IsCapsuleFree);

}  // namespace
