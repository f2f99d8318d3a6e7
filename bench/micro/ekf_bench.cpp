// EKF micro-benchmarks: the per-mode, per-step algebra that every belief update and every rollout
// step repeats. Compare with /work/shared/ANCHORS.md (fixed-size Eigen on this machine kind): predict
// 28.5 ns, one range-bearing update 80 ns, predict + 5 landmark updates 0.42 us.

#include <benchmark/benchmark.h>

#include <array>
#include <cstdint>
#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/sim/recovery.hpp"

#include "bench_support.hpp"

namespace {

using benchmark::Counter;
using m3p_bench::World;

constexpr int kLandmarks = 5;

// A mode a few centimetres off the truth with a converged-looking covariance: the typical prior of a
// per-step update during execution.
m3p::Gaussian PriorNearKidnap() {
  m3p::Gaussian g;
  g.mean = m3p_bench::KidnapPose() + m3p::Pose(0.03, -0.02, 0.01);
  g.cov = m3p::Pose(0.03 * 0.03, 0.03 * 0.03, 0.02 * 0.02).asDiagonal();
  return g;
}

// The five landmarks within range of the kidnap pose (14.5, 37, 1.57) of six_corridor: IDs 1, 2, 3 on
// the north wall and 10, 11 down the corridor.
std::array<m3p::Vec2, kLandmarks> KidnapLandmarks() {
  return {m3p::Vec2(15.0, 37.5), m3p::Vec2(14.5, 37.5), m3p::Vec2(14.0, 37.5), m3p::Vec2(14.5, 36.5),
          m3p::Vec2(14.5, 35.5)};
}

// Noisy measurement of landmark l from x (fixed stream, so every run times the same numbers).
m3p::Vec2 NoisyMeasure(const m3p::Pose& x, const m3p::Vec2& l, m3p::Rng& rng) {
  const m3p::SensorParams& p = World().sensor().params();
  const m3p::Vec2 h = m3p::LandmarkSensor::Measure(x, l);
  const double range = h[0] + p.sigma_range_m * rng.Normal();  // one draw per statement: fixed order
  const double bearing = m3p::WrapAngle(h[1] + p.sigma_bearing_rad * rng.Normal());
  return m3p::Vec2(range, bearing);
}

// EKF prediction of one Gaussian through the unicycle model (A P A^T + G Q G^T). The state evolves
// from call to call like a running filter and is reset every 1024 calls so that the covariance stays
// in its working range; the reset is amortised to well under 1% of a call.
void BM_EkfPredict(benchmark::State& state) {
  const m3p::UnicycleModel& motion = World().motion();
  const m3p::Control u(0.5, 0.3);
  const m3p::Gaussian g0 = PriorNearKidnap();
  m3p::Gaussian g = g0;
  std::uint32_t n = 0;
  for (auto _ : state) {
    m3p::EkfPredict(motion, u, &g);
    benchmark::DoNotOptimize(g);
    if ((++n & 1023u) == 0) g = g0;
  }
  state.counters["predicts/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EkfPredict);

// One EKF range-bearing update (EkfUpdateLandmark: Jacobian, 2x2 innovation inverse, Joseph-form
// covariance). Cycles over the five landmarks of the kidnap pose and restarts from the prior after each
// cycle, so each update sees a realistic prior; the reset costs one 96-byte copy per five updates.
void BM_EkfUpdateLandmark(benchmark::State& state) {
  const m3p::LandmarkSensor& sensor = World().sensor();
  const std::array<m3p::Vec2, kLandmarks> lm = KidnapLandmarks();
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {100});
  std::array<m3p::Vec2, kLandmarks> z;
  for (int j = 0; j < kLandmarks; ++j) z[j] = NoisyMeasure(m3p_bench::KidnapPose(), lm[j], rng);
  const m3p::Gaussian g0 = PriorNearKidnap();
  m3p::Gaussian g = g0;
  int j = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(m3p::EkfUpdateLandmark(sensor, lm[j], z[j], &g));
    benchmark::ClobberMemory();
    if (++j == kLandmarks) {
      j = 0;
      g = g0;
    }
  }
  state.counters["updates/s"] = Counter(static_cast<double>(state.iterations()), Counter::kIsRate);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EkfUpdateLandmark);

// One filter step as a rollout or the executed belief does it for one mode: predict, then five
// sequential landmark updates (the 0.42 us anchor). The robot drives a small circle at the kidnap pose
// (u = (0.1 m/s, 0.3 rad/s)); the 128 steps of truth and noisy measurements are precomputed and the
// filter restarts from the prior at the start of each 128-step cycle, so the filter is in steady state
// and every run times the same inputs.
void BM_EkfPredictPlus5Updates(benchmark::State& state) {
  constexpr int kSteps = 128;
  const m3p::UnicycleModel& motion = World().motion();
  const m3p::LandmarkSensor& sensor = World().sensor();
  const std::array<m3p::Vec2, kLandmarks> lm = KidnapLandmarks();
  const m3p::Control u(0.1, 0.3);
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {101});
  std::vector<std::array<m3p::Vec2, kLandmarks>> z(kSteps);
  m3p::Pose truth = m3p_bench::KidnapPose();
  for (int k = 0; k < kSteps; ++k) {
    truth = motion.Propagate(truth, u);
    for (int j = 0; j < kLandmarks; ++j) z[k][j] = NoisyMeasure(truth, lm[j], rng);
  }
  const m3p::Gaussian g0 = PriorNearKidnap();
  m3p::Gaussian g = g0;
  int k = 0;
  for (auto _ : state) {
    m3p::EkfPredict(motion, u, &g);
    for (int j = 0; j < kLandmarks; ++j) benchmark::DoNotOptimize(m3p::EkfUpdateLandmark(sensor, lm[j], z[k][j], &g));
    benchmark::ClobberMemory();
    if (++k == kSteps) {
      k = 0;
      g = g0;
    }
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["steps/s"] = Counter(n, Counter::kIsRate);
  state.counters["updates/s"] = Counter(n * kLandmarks, Counter::kIsRate);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EkfPredictPlus5Updates);

// UpdateWithObservations for one mode: what GaussianMixture::Update pays per mode and per step —
// margin-aware visibility prediction (PredictVisible with line-of-sight tests), association by ID
// (Mahalanobis ranking of same-ID pairs) and the EKF update of the associated pairs. The mode is the
// Algorithm 1 mode at the kidnap pose (14.5, 37, 1.57); the observation is one fixed noisy scan from
// there. Each call starts from the same prior (a 96-byte copy).
void BM_UpdateWithObservationsKidnap(benchmark::State& state) {
  const m3p::LandmarkSensor& sensor = World().sensor();
  const m3p::MeasurementUpdateParams& params = m3p_bench::Config().gmm.measurement;
  const m3p::Gaussian g0 = m3p_bench::KidnapBelief()[m3p_bench::KidnapModeIndex()].g;
  m3p::Rng rng(m3p_bench::Seed(), m3p::StreamPurpose::kMonteCarlo, {102});
  std::vector<m3p::LandmarkObservation> z;
  sensor.ObserveNoisy(m3p_bench::KidnapPose(), rng, &z);
  m3p::Gaussian g = g0;
  m3p::MeasurementFit fit;
  for (auto _ : state) {
    g = g0;
    fit = m3p::UpdateWithObservations(sensor, z, params, &g);
    benchmark::DoNotOptimize(fit);
    benchmark::DoNotOptimize(g);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["updates/s"] = Counter(n, Counter::kIsRate);
  state.counters["landmark-updates/s"] = Counter(n * fit.n_matched, Counter::kIsRate);
  state.counters["observed"] = fit.n_observed;
  state.counters["matched"] = fit.n_matched;
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_UpdateWithObservationsKidnap);

}  // namespace
