#include "episode_data.hpp"

#include <chrono>

#include "m3p/belief/particle_belief.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

class Recorder final : public EpisodeObserver {
 public:
  explicit Recorder(EpisodeData* data) : data_(data) {}
  void OnInitialBelief(const GaussianMixture&, const Pose& true_pose) override { Truth(true_pose); }
  void OnStep(int step, const Pose& true_pose, const GaussianMixture&) override {
    last_step_ = step;
    Truth(true_pose);
  }
  void OnSensorData(int step, const Control* control, const std::vector<LandmarkObservation>& z) override {
    EpisodeData::Event e;
    e.data = true;
    e.step = step;
    e.has_control = control != nullptr;
    if (control) e.control = *control;
    e.z = z;
    data_->events.push_back(std::move(e));
  }

 private:
  void Truth(const Pose& p) {
    EpisodeData::Event e;
    e.step = last_step_;
    e.truth = p;
    data_->events.push_back(std::move(e));
  }
  EpisodeData* data_;
  int last_step_ = 0;
};

// The shadow filter's judging (sim/shadow_filter.cpp), on any particle set.
class Judge {
 public:
  Judge(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed)
      : config_(&config), pf_(MakeParticleFilter(world, config, seed)) {}

  void Look(const std::vector<Pose>& poses, const std::vector<double>& log_weights, int step) {
    pf_.SetParticles(poses, log_weights);
    Look(pf_, step);
  }
  void Look(ParticleFilter& pf, int step) {
    const std::vector<ParticleCluster> clusters = pf.Clusters();
    converged_ = pf.Converged();
    const std::vector<ParticleCluster> hyp = Hypotheses(clusters, config_->particle_filter);
    estimate_ = hyp.empty() ? pf.Mean() : hyp.front().mean;
    step_ = step;
  }
  void Truth(const Pose& truth, ReplayResult* r) {
    last_truth_ = truth;
    if (r->localized || !converged_) return;
    r->localized = true;
    r->localized_step = step_;
    r->correct = Within(estimate_, truth);
  }
  void Finish(ReplayResult* r) const {
    r->converged_at_end = converged_;
    r->correct_at_end = converged_ && Within(estimate_, last_truth_);
  }

 private:
  bool Within(const Pose& e, const Pose& t) const {
    return (Position(e) - Position(t)).norm() <= config_->execution.correct_position_m &&
           std::abs(WrapAngle(e[2] - t[2])) <= config_->execution.correct_heading_rad;
  }
  const PlannerConfig* config_;
  ParticleFilter pf_;
  bool converged_ = false;
  int step_ = 0;
  Pose estimate_ = Pose::Zero();
  Pose last_truth_ = Pose::Zero();
};

// The replay loop every filter shares: a truth event goes to the judge; a data event is `update(e)`
// (timed: the filter's own work; it returns the particles it updated), then `look(step)` (the
// judging, not timed).
template <typename Update, typename Look>
void Replay(const EpisodeData& data, Judge& judge, ReplayResult* r, Update&& update, Look&& look) {
  for (const EpisodeData::Event& e : data.events) {
    if (!e.data) {
      judge.Truth(e.truth, r);
      continue;
    }
    const Clock::time_point t0 = Clock::now();
    const std::size_t n = update(e);
    r->compute_s += Seconds(t0, Clock::now());
    r->particle_updates += static_cast<double>(n);
    ++r->updates;
    look(e.step);
  }
  judge.Finish(r);
}

}  // namespace

EpisodeData RecordEpisode(const RecoveryWorld& world, const PlannerConfig& config, std::uint64_t seed,
                          const Executor& executor) {
  EpisodeData data;
  Recorder recorder(&data);
  data.record = RunRecovery(world, config, seed, executor, &recorder);
  return data;
}

ReplayResult ReplayOurs(const RecoveryWorld& world, const PlannerConfig& config, const EpisodeData& data,
                        ParticleLikelihoodKind likelihood, std::uint64_t seed, const Executor& executor) {
  PlannerConfig c = config;
  c.particle_filter.likelihood = likelihood;
  ReplayResult r;
  r.filter = likelihood == ParticleLikelihoodKind::kExact  ? "m3p (exact)"
             : likelihood == ParticleLikelihoodKind::kGrid ? "m3p (grid)"
                                                           : "m3p (fast)";
  ParticleFilter pf = MakeParticleFilter(world, c, seed);
  Judge judge(world, c, seed);
  bool initialized = false;
  Replay(
      data, judge, &r,
      [&](const EpisodeData::Event& e) {
        if (!initialized) {
          pf.InitializeGlobal(executor);
          r.initial_particles = pf.size();
          initialized = true;
        }
        const std::size_t n = pf.size();
        if (e.has_control) pf.Predict(e.control, executor);
        pf.Update(e.z, c.gmm.measurement, executor);
        return n;
      },
      [&](int step) { judge.Look(pf, step); });
  return r;
}

ReplayResult ReplayMrpt(const RecoveryWorld& world, const PlannerConfig& config, const EpisodeData& data,
                        MrptLikelihood likelihood, std::uint64_t seed) {
  ReplayResult r;
  r.filter = std::string("MRPT (") + MrptLikelihoodName(likelihood) + ")";
  MrptMcl mcl(world.sensor(), world.motion(), config.particle_filter, config.gmm.measurement, likelihood, seed);
  Judge judge(world, config, seed);
  {
    // The same initial particles as m3p's filter (its global initialisation for this seed), not
    // part of MRPT's timed work.
    ParticleFilter init = MakeParticleFilter(world, config, seed);
    init.InitializeGlobal();
    mcl.SetParticles(init.poses(), init.log_weights());
    r.initial_particles = init.size();
  }
  Replay(
      data, judge, &r,
      [&](const EpisodeData::Event& e) {
        const std::size_t n = mcl.size();
        mcl.Step(e.has_control ? &e.control : nullptr, e.z);
        return n;
      },
      [&](int step) { judge.Look(mcl.poses(), mcl.log_weights(), step); });
  return r;
}

}  // namespace m3p
