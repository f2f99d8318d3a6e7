#include "m3p/belief/particle_belief.hpp"

#include <cmath>
#include <limits>

#include "m3p/common/error.hpp"

namespace m3p {

std::vector<ParticleCluster> Hypotheses(const std::vector<ParticleCluster>& clusters,
                                        const ParticleFilterParams& params) {
  std::vector<ParticleCluster> out;
  for (const ParticleCluster& c : clusters)
    if (c.weight >= params.min_cluster_weight) out.push_back(c);
  return out;
}

GaussianMixture ModesFromClusters(const std::vector<ParticleCluster>& clusters, const ParticleFilterParams& params) {
  std::vector<Mode> modes;
  Mat3 floor = Mat3::Zero();
  floor.diagonal() << params.kernel.sigma_m * params.kernel.sigma_m, params.kernel.sigma_m * params.kernel.sigma_m,
      params.kernel.sigma_rad * params.kernel.sigma_rad;
  const std::vector<ParticleCluster> hypotheses = Hypotheses(clusters, params);
  for (std::size_t i = 0; i < hypotheses.size(); ++i) {
    Mode m;
    m.g.mean = hypotheses[i].mean;
    m.g.cov = hypotheses[i].cov + floor;
    Symmetrize(&m.g.cov);
    m.weight = hypotheses[i].weight;
    m.label = static_cast<int>(i);
    modes.push_back(m);
  }
  return GaussianMixture(std::move(modes));  // normalises the weights
}

std::vector<int> MatchLabels(const GaussianMixture& previous, double gate_m, double gate_rad,
                             const GaussianMixture& next) {
  std::vector<char> taken(previous.size(), 0);
  std::vector<int> labels;
  for (const Mode& m : next.modes()) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t p = 0; p < previous.size(); ++p) {
      if (taken[p]) continue;
      const Mode& q = previous[p];
      const double d = (Position(m.g.mean) - Position(q.g.mean)).norm();
      const double gate = std::max(gate_m, 3.0 * std::sqrt(std::max(0.0, MaxPositionVariance(q.g.cov))));
      if (d > gate || std::abs(WrapAngle(m.g.mean[2] - q.g.mean[2])) > gate_rad) continue;
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(p);
      }
    }
    if (best >= 0) taken[best] = 1;
    labels.push_back(best >= 0 ? previous[best].label : -1);
  }
  return labels;
}

ParticleBelief::ParticleBelief(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                               double robot_radius_m, const ParticleFilterParams& params,
                               const MeasurementUpdateParams& rules, int max_iterations, int stable_iterations,
                               std::uint64_t seed)
    : pf_(map, motion, sensor, robot_radius_m, params, seed),
      rules_(rules),
      max_iterations_(max_iterations),
      stable_iterations_(stable_iterations) {}

void ParticleBelief::StartFrom(const GaussianMixture& /*belief*/) {
  throw InputError("planner configuration", "belief", "a given start belief needs belief = gmm");
}

void ParticleBelief::Recluster() {
  const std::vector<ParticleCluster> clusters = pf_.Clusters();
  converged_ = pf_.Converged();
  kld_bound_ = pf_.KldBound(clusters);
  // Candidates down to the hysteresis threshold; those below min_cluster_weight stay only when they
  // continue a hypothesis.
  ParticleFilterParams relaxed = pf_.params();
  relaxed.min_cluster_weight = 0.5 * pf_.params().min_cluster_weight;
  const GaussianMixture candidates = ModesFromClusters(clusters, relaxed);
  // A hypothesis moves at most a step's motion between updates; the gate is two KLD bins.
  const std::vector<int> continued =
      MatchLabels(modes_, 2.0 * pf_.params().bin_size_m, 2.0 * pf_.params().bin_heading_rad, candidates);
  std::vector<Mode> kept;
  std::size_t i = 0;
  for (const ParticleCluster& c : Hypotheses(clusters, relaxed)) {
    Mode m = candidates[i];
    m.weight = c.weight;  // the cluster's own weight (candidates are renormalised)
    if (continued[i] >= 0 || c.weight >= pf_.params().min_cluster_weight) {
      m.label = continued[i] >= 0 ? continued[i] : next_label_++;
      kept.push_back(m);
    }
    ++i;
  }
  modes_ = GaussianMixture(std::move(kept));  // renormalises
}

BeliefGenerationStats ParticleBelief::Generate(const SenseFn& sense, const Executor& ex) {
  BeliefGenerationStats stats;
  pf_.InitializeGlobal(ex);
  stats.samples = pf_.size();
  std::vector<LandmarkObservation> z;
  int stable = 0, last_count = -1;
  while (stats.iterations < max_iterations_) {
    sense(stats.iterations, &z);
    pf_.Update(z, rules_, ex);
    ++stats.iterations;
    Recluster();
    const int count = static_cast<int>(modes_.size());
    stable = count == last_count ? stable + 1 : 1;
    last_count = count;
    if (converged_ || stable >= stable_iterations_) break;
  }
  return stats;
}

void ParticleBelief::Move(const Control& u, const Executor& ex) { pf_.Predict(u, ex); }

void ParticleBelief::Bump(const Control& u, const BumpEvidence& e, const Executor& ex) {
  pf_.ApplyBump(u, e.min_tolerance_m, ex);
}

void ParticleBelief::Observe(const std::vector<LandmarkObservation>& z, const Executor& ex) {
  pf_.Update(z, rules_, ex);
  Recluster();
}

}  // namespace m3p
