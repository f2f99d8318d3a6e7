#pragma once
// The particle-filter baseline: Monte Carlo localization as ROS AMCL (pf.c, pf_kdtree.c) does it,
// without its known faults, on the same models and measurement rules as the Gaussian mixture.
//
//   - Global initialisation: poses uniform over the free space (the robot disk collision free),
//     heading uniform in [-pi, pi).
//   - Motion update: each particle samples eq. 10 with the control-dependent noise Q(u)
//     (UnicycleModel::SampleNoise); a particle whose robot disk ends in collision gets weight 0 (the
//     true robot cannot be there: the particle form of the constraint the mixture applies to its
//     modes).
//   - Measurement update: log w_i += -D_i^2 / 2 with D_i^2 from FitParticle (measurement_update.hpp):
//     the mixture's association, visibility and unexplained-measurement rules for a hypothesis
//     N(x_i, K) with the smoothing kernel K (zero: the textbook point particle).
//   - Resampling: systematic (low-variance) resampling, O(N), when N_eff = 1 / sum w_i^2 falls below
//     `resample_ess_fraction` N, or when augmented MCL wants to inject particles.
//   - KLD-sampling (Fox 2003): the resampled set has n = (k-1)/(2 eps) (1 - 2/(9(k-1)) +
//     sqrt(2/(9(k-1))) z)^3 particles, k the number of occupied bins (bin_size_m x bin_size_m x
//     bin_heading_rad), z = Phi^{-1}(kld_confidence) (the true quantile: AMCL passes 0.99 itself),
//     clamped to [min_particles, max_particles].
//   - Augmented MCL (Thrun et al., Probabilistic Robotics, table 8.3): w_slow += alpha_slow (w_avg -
//     w_slow), w_fast likewise, with w_avg the predictive likelihood of everything the weights used
//     since the last measurement update: the mass that survived the collision and bump evidence of
//     the motion updates (the likelihood p(free | x) in {0, 1} the weights apply) times the
//     observation's sum_i w_i p(z|x_i);
//     a fraction max(0, 1 - w_fast / w_slow) of the resampled set is drawn from the global
//     initialisation distribution.
//   - Hypotheses: connected components of occupied bins (26-neighbourhood, heading bins wrap around),
//     each with its weight, mean (heading: the weighted circular mean) and full 3x3 covariance.
//   - Converged: every particle of the hypotheses (clusters holding at least `min_cluster_weight`)
//     within `converged_radius_m` of their weighted mean and within `converged_heading_rad` of their
//     circular mean heading.
//
// Determinism and threads: particles are processed in blocks of `block_size` (fixed, independent of
// the thread count). Motion noise of block b at motion step s comes from the stream (seed,
// kParticleFilter, {kMotion, s, b}), initial and injected poses likewise from their own streams, the
// resampling comb from (seed, kParticleFilter, {kResample, update}). Motion and measurement run per
// block through the Executor; reductions combine per-block partial results in block order;
// resampling and clustering are serial. The filter is therefore bit-identical with any executor.
// A ParticleFilter is not thread safe itself (it owns scratch space); the models it references are
// shared read-only.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

/// How a particle's likelihood is computed. kExact and kGrid give the same predictions, so the same
/// weights, bit for bit (tests/visibility_grid_test.cpp): the grid only answers the occlusion rule
/// ahead of time. kFast changes results (measured on results: ALGORITHMS.md, "The fast likelihood").
enum class ParticleLikelihoodKind {
  kExact,  ///< LandmarkSensor::PredictVisible per particle (the reference)
  kGrid,   ///< the particles at the kernel floor through a VisibilityGrid built on the first update
  /// kGrid, and the particles at the kernel floor charge each pair the cost linearised at the
  /// observation (ParticleLikelihood::LinearizeAt: no arctangent, square root or division per pair);
  /// the coarser kernels keep the exact cost, which their spread needs.
  kFast,
};

struct ParticleFilterParams {
  std::size_t initial_particles = 100000;  ///< particles of the global initialisation (about, for a lattice)
  /// Global initialisation on a regular lattice with a random offset (as Algorithm 1 samples the
  /// mixture's modes) instead of independent draws: every pose has a particle within half a cell, and
  /// look-alike places get equally dense samples.
  bool lattice_initialization = true;
  std::size_t min_particles = 3000;        ///< KLD-sampling's lower clamp
  std::size_t max_particles = 50000;       ///< KLD-sampling's upper clamp
  /// KLD-sampling keeps at least this many particles per hypothesis (a connected cluster of at least
  /// min_cluster_weight, counted before each resampling): n = clamp(max(Fox's bound, this x
  /// hypotheses), min, max). Fox's bound sizes one posterior histogram; with look-alike hypotheses a
  /// thinly sampled one dies of noise (ALGORITHMS.md, "KLD-sampling that keeps every hypothesis
  /// dense"). 0: Fox's bound alone.
  std::size_t particles_per_hypothesis = 0;
  std::size_t block_size = 256;            ///< particles per random stream and per parallel task
  double resample_ess_fraction = 0.5;      ///< resample when N_eff < this x N
  bool kld_sampling = true;                ///< adapt the count (false: keep the current count)
  double kld_epsilon = 0.05;               ///< KLD bound's epsilon (AMCL pf_err)
  double kld_confidence = 0.99;            ///< 1 - delta; z = Phi^{-1}(this) (AMCL pf_z)
  double bin_size_m = 0.5;                 ///< KLD and cluster bin size in x and y
  double bin_heading_rad = 0.17453292520;  ///< KLD and cluster bin size in heading (10 degrees)
  bool augmented = true;                   ///< augmented MCL's random injection
  double alpha_slow = 0.001;               ///< w_slow's smoothing rate
  double alpha_fast = 0.1;                 ///< w_fast's smoothing rate
  /// Inject only when max(0, 1 - w_fast / w_slow) exceeds this (0: Thrun's and AMCL's rule). With a
  /// handful of landmarks in view the per-step log likelihood of a healthy filter has a standard
  /// deviation of about sqrt(landmarks), so w_fast dips below w_slow on about every other step.
  double min_injection_fraction = 0.5;
  ParticleKernel initial_kernel{0.3, 0.35};  ///< kernel of a particle drawn from the global distribution
  double kernel_decay = 0.5;                 ///< each resampling generation shrinks the kernel by this ...
  ParticleKernel kernel{0.02, 0.01};         ///< ... down to this floor (zero: point particles)
  bool roughen = true;                       ///< jitter each copy by its generation's kernel ...
  double roughening_scale = 0.25;            ///< ... times this, once at the floor
  double min_cluster_weight = 0.01;          ///< lighter clusters are not hypotheses (the mixture's delta_w)
  double converged_radius_m = 0.5;           ///< converged: every particle of the hypotheses this close ...
  double converged_heading_rad = 0.2;        ///< ... to their mean, and this close to their mean heading
  ParticleLikelihoodKind likelihood = ParticleLikelihoodKind::kGrid;  ///< see ParticleLikelihoodKind
  /// The cell of the filter's precomputed grids: the visibility grid (kGrid, kFast; grown so that it
  /// has at most 2^22 cells) and the motion update's FreeDiskGrid (at most 2^20 cells).
  double grid_cell_m = 0.1;
};

/// The fields of ParticleFilterParams as parameters (sim/params.cpp mounts them as "pf.*").
const ParamDecls<ParticleFilterParams>& ParticleFilterParamDecls();

/// Validates the parameters; throws InputError naming `source` and the field.
void ValidateParticleFilterParams(const ParticleFilterParams& params, const std::string& source);

/// Fox's KLD-sampling bound for k occupied bins (not clamped, rounded up); 1 for k <= 1.
std::size_t KldSampleBound(std::size_t k, double epsilon, double z);

/// Systematic (low-variance) resampling: `n` draws from the normalised weights `w` with the comb
/// (u0 + j) / n, j = 0..n-1, u0 in [0, 1). Appends the chosen indices (ascending) to *out. O(|w| + n).
/// Particle i is chosen floor(n w_i) or ceil(n w_i) times.
void SystematicResample(const std::vector<double>& w, std::size_t n, double u0, std::vector<std::size_t>* out);

/// One hypothesis of the particle set.
struct ParticleCluster {
  double weight = 0.0;  ///< summed normalised weight
  Pose mean = Pose::Zero();
  Mat3 cov = Mat3::Zero();  ///< weighted covariance about the mean (heading deviations wrapped)
  std::size_t particles = 0;
  std::size_t bins = 0;
};

/// A dense grid of pose bins over a world's bounds (x, y cells; heading cells wrap around), with the
/// bookkeeping to count occupied bins and find their connected components in O(N + occupied bins).
/// Scratch space: not thread safe.
class PoseBinGrid {
 public:
  PoseBinGrid(const Bounds& bounds, double bin_size_m, double bin_heading_rad);

  /// Number of distinct bins holding the given poses (those with positive weight when weights given).
  std::size_t CountOccupied(const std::vector<Pose>& poses, const std::vector<double>* weights = nullptr);

  /// The connected components of occupied bins (26-neighbourhood, heading wrap) of the particles of
  /// positive weight, as clusters ordered by decreasing weight (ties: first particle index). `weights`
  /// are normalised linear weights. *particle_cluster (optional) receives each particle's cluster
  /// index (-1 for weight 0).
  std::vector<ParticleCluster> Cluster(const std::vector<Pose>& poses, const std::vector<double>& weights,
                                       std::vector<int>* particle_cluster = nullptr);

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nh() const { return nh_; }

 private:
  std::size_t BinOf(const Pose& p) const;
  void Reset();
  Bounds bounds_;
  double cell_m_, cell_rad_;
  int nx_, ny_, nh_;
  std::vector<std::int32_t> slot_;     // per bin: index into occupied_ or -1
  std::vector<std::size_t> occupied_;  // bins touched since the last reset
};

/// What one measurement update did.
struct ParticleUpdateStats {
  double log_predictive_likelihood = 0.0;  ///< log w_avg = log sum_i w_i exp(-D_i^2 / 2)
  /// log of the weight that survived the collision and bump evidence since the last update (0: none
  /// ruled out); part of augmented MCL's w_avg.
  double log_motion_evidence = 0.0;
  double effective_sample_size = 0.0;      ///< after the update, before resampling
  double w_slow = 0.0, w_fast = 0.0;
  double injection_fraction = 0.0;  ///< max(0, 1 - w_fast / w_slow)
  bool resampled = false;
  bool reinitialized = false;  ///< every particle had weight 0: global re-initialisation
  std::size_t particles_before = 0;
  std::size_t particles_after = 0;
  std::size_t injected = 0;
  std::size_t occupied_bins = 0;  ///< k of the KLD bound (0 when not resampled)
};

class ParticleFilter {
 public:
  /// The referenced models must outlive the filter. Throws InputError for invalid parameters.
  ParticleFilter(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                 double robot_radius_m, ParticleFilterParams params, std::uint64_t seed);

  const ParticleFilterParams& params() const { return p_; }
  std::size_t size() const { return poses_.size(); }
  const std::vector<Pose>& poses() const { return poses_; }
  /// Normalised log weights (log 0 = -inf for particles ruled out).
  const std::vector<double>& log_weights() const { return logw_; }
  /// Normalised linear weights (computed on each call).
  std::vector<double> Weights() const;

  /// Global initialisation with params().initial_particles particles.
  void InitializeGlobal(const Executor& ex = Serial());
  /// Replaces the particle set (weights normalised here; log weights of -inf allowed). For tests and
  /// for starting from a known distribution.
  void SetParticles(std::vector<Pose> poses, std::vector<double> log_weights);

  /// Motion update with control u (eq. 10, sampled).
  void Predict(const Control& u, const Executor& ex = Serial());

  /// The bump measurement of a robot with a bumper: u was commanded and the bumper stopped the robot
  /// where it was. Each particle samples its motion as Predict does (the next motion stream); where its
  /// robot disk grown by `tolerance_m` ends free, u would not have bumped there and the particle is
  /// ruled out; the others stay where they were (the robot did not move).
  void ApplyBump(const Control& u, double tolerance_m, const Executor& ex = Serial());

  /// Measurement update with the observation z under the shared measurement rules, then augmented
  /// MCL's averages and, when due, KLD resampling with injection.
  ParticleUpdateStats Update(const std::vector<LandmarkObservation>& z, const MeasurementUpdateParams& rules,
                             const Executor& ex = Serial());

  /// Forces a resampling now (with the current injection fraction); returns the new count.
  std::size_t Resample(const Executor& ex = Serial());

  /// The hypotheses (connected components of occupied bins), heaviest first.
  std::vector<ParticleCluster> Clusters();
  /// Weighted mean (circular mean heading) of the particles of positive weight.
  Pose Mean() const;
  /// Every particle of the hypotheses (clusters of at least min_cluster_weight) within the
  /// convergence bounds of their weighted mean.
  bool Converged();

  /// KLD-sampling's bound for the current set, unclamped: KldSampleBound of the bins its particles of
  /// positive weight occupy (what the count would follow without [min_particles, max_particles]),
  /// from the set's Clusters() (their bins partition the occupied ones).
  std::size_t KldBound(const std::vector<ParticleCluster>& clusters) const;

  double w_slow() const { return w_slow_; }
  /// Augmented MCL's current injection fraction max(0, 1 - w_fast / w_slow).
  double injection_fraction() const { return injection_fraction_; }
  double w_fast() const { return w_fast_; }

  /// The visibility grid of the kernel floor's margin (kGrid or kFast, after the first update; else null).
  const VisibilityGrid* visibility_grid() const { return visibility_.get(); }

 private:
  void LatticePoses(std::uint64_t epoch, std::vector<Pose>* out) const;
  void DrawFreePoses(std::uint64_t key_kind, std::uint64_t epoch, std::size_t n, std::vector<Pose>* out,
                     const Executor& ex) const;
  void NormalizeLogWeights(const Executor& ex, double* log_total, double* ess);
  std::size_t ResampleImpl(double injection_fraction, std::uint64_t update, const Executor& ex, std::size_t* occupied,
                           std::size_t* injected);
  ParticleKernel KernelOfGeneration(int generation) const;
  int FloorGeneration() const;
  std::size_t NumBlocks(std::size_t n) const { return (n + p_.block_size - 1) / p_.block_size; }

  const CollisionMap* map_;
  const UnicycleModel* motion_;
  const LandmarkSensor* sensor_;
  double robot_radius_m_;
  ParticleFilterParams p_;
  std::uint64_t seed_;
  double kld_z_;
  std::vector<Pose> poses_;
  std::vector<double> logw_;
  std::vector<std::uint8_t> generation_;  // kernel generation: 0 for global draws, +1 per resampling
  double w_slow_ = 0.0, w_fast_ = 0.0;
  double injection_fraction_ = 0.0;
  double pending_log_evidence_ = 0.0;  // log of the mass the motion evidence left since the last update
  std::uint64_t motion_steps_ = 0;  // stream index of the next motion update
  std::uint64_t updates_ = 0;       // stream index of the next measurement update / resampling
  std::uint64_t initializations_ = 0;
  PoseBinGrid grid_;
  std::shared_ptr<const VisibilityGrid> visibility_;  // built on the first update that needs it
  std::shared_ptr<const FreeDiskGrid> free_disk_;     // the robot's disk, built on the first Predict
  // Scratch reused across updates.
  std::vector<double> block_a_, block_b_, block_c_;
  std::vector<double> weights_;
  std::vector<std::size_t> ancestors_;
  std::vector<Pose> new_poses_, injected_poses_;
  std::vector<std::uint8_t> new_generation_;
};

}  // namespace m3p
