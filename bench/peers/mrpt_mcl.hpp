#pragma once
// The independent particle-filter peer (issue 20): MRPT 2.5's Monte Carlo localization
// (mrpt::slam::CMonteCarloLocalization2D driven by mrpt::bayes::CParticleFilter), run on m3p's worlds
// on exactly the controls and observations an m3p episode produced. This header does not include
// MRPT (the implementation does): it is built only when CMake finds mrpt-slam (M3P_HAVE_MRPT).
//
// What MRPT can and cannot express of m3p's sensor (profiles/ALGORITHMS.md, "The particle filter
// checked against MRPT"):
//   - MRPT 2.5 has no observation likelihood for range-bearing landmark observations at all: its
//     landmark map (mrpt::maps::CLandmarksMap) scores range-only beacon readings
//     (CObservationBeaconRanges), pairing each reading with the FIRST landmark of the map carrying its
//     ID, so look-alike landmarks (many sharing an ID) cannot be expressed there; it has no
//     visibility rule (range, field of view, occlusion) and no obstacles in its motion update.
//   - So the peer is MRPT's filter (its motion sampling from CActionRobotMovement2D's Gaussian
//     odometry model, its KLD-sampling, its resampling, its log-weight dynamic range clamp) over a
//     metric map of ours (a CMetricMap whose computeObservationLikelihood MRPT calls per particle),
//     with one of two likelihoods:
//       kShared:   m3p's shared rules (ParticleLikelihood at the kernel floor, log w = -D^2 / 2), so
//                  the filters differ only in the machinery: where the two disagree, the cause is
//                  the filter, not the sensor model;
//       kTextbook: the textbook landmark model of MCL (Thrun et al., Probabilistic Robotics, table
//                  6.4) with unknown correspondence among look-alikes: each observation scores the
//                  likeliest landmark of its ID (Gaussian in range and bearing with eq. 11's noise),
//                  mixed with a uniform outlier density over the sensor's range and bearings; no
//                  visibility rule (a landmark that should be seen and is not costs nothing).
//   - Neither rules out a particle that drives into a wall (MRPT's motion update knows no map).
//
// Determinism: MRPT draws from its global generator (mrpt::random::getRandomGenerator()), replaced
// by a fresh one seeded from (seed, kParticleFilter) when an MrptMcl is built: a run is a function
// of its seed as long as one MrptMcl at a time steps (the generator is the process's).

#include <cstdint>
#include <memory>
#include <vector>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

enum class MrptLikelihood { kShared, kTextbook };
const char* MrptLikelihoodName(MrptLikelihood kind);

/// The textbook landmark log-likelihood of MCL with look-alikes (kTextbook above), at pose x:
/// sum over observations of log(max(max_j N(z | h(x, l_j), R_j), outlier density)), j over the
/// landmarks with the observation's ID, outlier density 1 / (range_m * 2 pi).
double TextbookLandmarkLogLikelihood(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                     const Pose& x);

class MrptMcl {
 public:
  /// `pf` gives the budgets (particles_min / particles_max as KLD's clamps, its bins, epsilon and
  /// confidence) and the kernel floor of the shared likelihood; `rules` the shared measurement rules.
  MrptMcl(const LandmarkSensor& sensor, const UnicycleModel& motion, const ParticleFilterParams& pf,
          const MeasurementUpdateParams& rules, MrptLikelihood likelihood, std::uint64_t seed);
  ~MrptMcl();
  MrptMcl(const MrptMcl&) = delete;
  MrptMcl& operator=(const MrptMcl&) = delete;

  /// Replaces MRPT's particle set (log weights; -inf allowed).
  void SetParticles(const std::vector<Pose>& poses, const std::vector<double>& log_weights);
  /// One step of MRPT's filter: the odometry of `control` (null: standing still, no motion update)
  /// and the observation z, through CParticleFilter::executeOn (pfStandardProposal, KLD-sampling
  /// when pf.kld_sampling).
  void Step(const Control* control, const std::vector<LandmarkObservation>& z);
  /// The observation update alone on the current particles (no motion, no resampling): for the
  /// per-particle cost beside ours on the same particles.
  void WeighOnly(const std::vector<LandmarkObservation>& z);

  std::size_t size() const;
  std::vector<Pose> poses() const;
  std::vector<double> log_weights() const;  ///< as MRPT keeps them (not normalised)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace m3p
