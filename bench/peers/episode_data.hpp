#pragma once
// An m3p episode's data, recorded and replayed through particle filters (issue 20): the controls and
// observations a recovery fed its belief, from the first observation of the initial belief on, with
// the true pose at every point the shadow filter (sim/shadow_filter.hpp) checks convergence. Each
// filter meets exactly that data and is judged by the same rules as the shadow filter: converged as
// ParticleFilter::Converged() says of its particles, correct when the heaviest hypothesis is within
// the episode's `correct` tolerances of the truth at that moment.

#include <cstdint>
#include <string>
#include <vector>

#include "m3p/sim/recovery.hpp"
#include "mrpt_mcl.hpp"

namespace m3p {

struct EpisodeData {
  struct Event {
    bool data = false;  ///< true: a measurement update (control, z); false: a truth check (truth)
    int step = 0;
    bool has_control = false;
    Control control = Control::Zero();
    std::vector<LandmarkObservation> z;
    Pose truth = Pose::Zero();
  };
  std::vector<Event> events;
  RecoveryRecord record;  ///< the episode's own record
};

/// Runs the recovery of `world` (its scenario's kidnap pose) with `config` and records its data.
EpisodeData RecordEpisode(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                          const Executor& executor);

/// One filter replayed on one episode's data.
struct ReplayResult {
  std::string filter;
  std::size_t initial_particles = 0;
  bool localized = false;   ///< converged at some update
  int localized_step = -1;  ///< executed steps at its first convergence
  bool correct = false;     ///< its first convergence was within the tolerances of the truth
  bool converged_at_end = false;
  bool correct_at_end = false;
  int updates = 0;
  double compute_s = 0.0;          ///< the filter's own work (motion + measurement + resampling), not the judging
  double particle_updates = 0.0;   ///< sum over updates of the particles updated
  double mean_particles() const { return updates > 0 ? particle_updates / updates : 0.0; }
  double ns_per_particle() const { return particle_updates > 0 ? compute_s * 1e9 / particle_updates : 0.0; }
};

/// Replays through m3p's particle filter (config.particle_filter with `likelihood`) from its global
/// initialisation, on `executor`.
ReplayResult ReplayOurs(const RecoveryWorld& world, const PlannerConfig& config, const EpisodeData& data,
                        ParticleLikelihoodKind likelihood, std::uint64_t seed, const Executor& executor);

/// Replays through MRPT's filter (MrptMcl) from the same initial particles as ReplayOurs.
ReplayResult ReplayMrpt(const RecoveryWorld& world, const PlannerConfig& config, const EpisodeData& data,
                        MrptLikelihood likelihood, std::uint64_t seed);

}  // namespace m3p
