#include "m3p/planning/rollout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "m3p/belief/gaussian.hpp"
#include "m3p/common/error.hpp"

namespace m3p {

double WeightEntropy(const GaussianMixture& belief) {
  double sum = 0.0;
  for (const Mode& m : belief.modes()) sum += m.weight;
  if (!(sum > 0.0)) return 0.0;
  double h = 0.0;
  for (const Mode& m : belief.modes()) {
    const double w = m.weight / sum;
    if (w > 0.0) h -= w * std::log(w);
  }
  return h;
}

RolloutResult RolloutPolicy(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t hypothesis,
                            const Models& models, const GmmParams& gmm, const RolloutParams& params) {
  RolloutResult r;
  r.modes_before = static_cast<int>(belief.size());
  r.entropy_before = WeightEntropy(belief);
  GaussianMixture b = belief;
  Pose x = belief[hypothesis].g.mean;
  thread_local std::vector<LandmarkObservation> z;
  const double dt = models.motion->params().dt_s;
  const std::size_t n =
      params.max_steps > 0 ? std::min<std::size_t>(controls.size(), params.max_steps) : controls.size();
  const bool paper = params.collision_model == CollisionModel::kPaper;
  const bool avoidable = params.collision_model == CollisionModel::kAvoidable;
  // kAvoidable: the mode count and entropy after every step, to report them where execution replans.
  thread_local std::vector<int> counts;
  thread_local std::vector<double> entropies;
  if (avoidable) {
    counts.assign(1, r.modes_before);
    entropies.assign(1, r.entropy_before);
  }
  for (std::size_t k = 1; k <= n && b.size() > 1; ++k) {
    const Control& u = controls[k - 1];
    const std::size_t before = b.size();
    x = models.motion->Propagate(x, u);
    models.sensor->Observe(x, &z);
    b.Predict(*models.motion, u);
    b.Update(*models.sensor, z, gmm, dt);
    r.steps = static_cast<int>(k);
    const bool robot_collided = !models.IsFree(x);
    bool collided = robot_collided;
    if (paper || avoidable) {
      for (std::size_t m = 0; m < b.size() && !collided; ++m) collided = !models.IsFree(b[m].g.mean);
    } else if (!robot_collided && params.remove_impossible_modes) {
      b.RemoveImpossibleWith(*models.map, models.robot_radius_m, gmm);
    }
    if (r.first_change_step < 0 && b.size() != before) r.first_change_step = static_cast<int>(k);
    if (avoidable) {
      counts.push_back(static_cast<int>(b.size()));
      entropies.push_back(WeightEntropy(b));
    }
    if (collided) {
      r.collision_step = static_cast<int>(k);
      r.robot_collided = robot_collided;
      if (avoidable) {
        // Execution replans `lookahead_steps` before the collision: report the belief of that step.
        const std::size_t seen = k > static_cast<std::size_t>(params.lookahead_steps) ? k - params.lookahead_steps : 0;
        r.modes_after = counts[seen];
        r.entropy_after = entropies[seen];
        r.risk_collision = robot_collided && static_cast<int>(k) <= params.unprotected_steps;
        if (r.risk_collision) r.gain -= params.c_fail / static_cast<double>(k);
        r.gain += r.modes_before - r.modes_after;
        return r;
      }
      r.risk_collision = robot_collided;
      r.gain -= params.c_fail / static_cast<double>(k);
      break;
    }
  }
  r.modes_after = static_cast<int>(b.size());
  r.entropy_after = WeightEntropy(b);
  r.gain += r.modes_before - r.modes_after;
  return r;
}

namespace {

// One noise-free observation of the fast model (ID, range, bearing), from a mode's noise-free mean.
struct FastObs {
  int id;
  double range_m, bearing_rad;
};

// Visibility margins and agreement tolerances of a mode, from its covariance exactly as
// UpdateWithObservations derives a mode's margins.
struct Tolerance {
  double margin_m = 0.0, margin_rad = 0.0;
  double sigma_p2 = 0.0, sigma_th2 = 0.0;  // largest position variance, heading variance
  double sigmas = 1.0;

  Tolerance() = default;
  Tolerance(const Gaussian& g, const MeasurementUpdateParams& mp, double agreement_sigmas) : sigmas(agreement_sigmas) {
    sigma_p2 = std::max(0.0, MaxPositionVariance(g.cov));
    sigma_th2 = std::max(0.0, g.cov(2, 2));
    margin_m = std::clamp(mp.margin_sigmas * std::sqrt(sigma_p2), mp.margin_min_m, mp.margin_max_m);
    margin_rad = std::max(mp.margin_min_rad, mp.margin_sigmas * std::sqrt(sigma_th2));
  }
  // Range and bearing tolerances for a landmark at range r: `sigmas` innovation standard deviations
  // (sensor noise plus the pose uncertainty projected on the measurement).
  void At(const LandmarkSensor& sensor, double r, double* tol_r, double* tol_b) const {
    const Mat2 noise = sensor.NoiseCovariance(r);
    *tol_r = sigmas * std::sqrt(noise(0, 0) + sigma_p2);
    *tol_b = sigmas * std::sqrt(noise(1, 1) + sigma_th2 + sigma_p2 / std::max(r * r, 1e-2));
  }
  bool Close(const FastObs& a, const FastObs& b, const LandmarkSensor& sensor) const {
    if (a.id != b.id) return false;
    const SensorParams& sp = sensor.params();
    const double sr = sp.eta_range * a.range_m + sp.sigma_range_m;
    const double sb = sp.eta_bearing * a.range_m + sp.sigma_bearing_rad;
    const double dr = a.range_m - b.range_m, db = WrapAngle(a.bearing_rad - b.bearing_rad);
    const double s2 = sigmas * sigmas;
    return dr * dr <= s2 * (sr * sr + sigma_p2) &&
           db * db <= s2 * (sb * sb + sigma_th2 + sigma_p2 / std::max(a.range_m * a.range_m, 1e-2));
  }
  // Would a mode with these margins count a landmark seen at o as only maybe visible (near the range
  // limit or the edge of the field of view)?
  bool Marginal(const FastObs& o, const SensorParams& sp) const {
    if (o.range_m > sp.range_m - margin_m || sp.NearTheNearLimit(o.range_m, margin_m)) return true;
    if (sp.half_fov_rad >= kPi) return false;
    const double slack = margin_rad + (margin_m >= o.range_m ? kPi : std::asin(margin_m / o.range_m));
    return std::abs(o.bearing_rad) > sp.half_fov_rad - slack;
  }
};

// Pairs the observations of a and b greedily (each a partner at most once); used_a / used_b mark the
// partnered ones.
void Pair(const std::vector<FastObs>& a, const std::vector<FastObs>& b, const Tolerance& t,
          const LandmarkSensor& sensor, std::vector<char>* used_a, std::vector<char>* used_b) {
  used_a->assign(a.size(), 0);
  used_b->assign(b.size(), 0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j)
      if (!(*used_b)[j] && t.Close(a[i], b[j], sensor)) {
        (*used_a)[i] = (*used_b)[j] = 1;
        break;
      }
}

// The same observation: every observation has a partner.
bool SameObservation(const std::vector<FastObs>& a, const std::vector<FastObs>& b, const Tolerance& t,
                     const LandmarkSensor& sensor) {
  if (a.size() != b.size()) return false;
  // Both lists are sorted by (ID, range): look-alike observations pair up in order.
  bool in_order = true;
  for (std::size_t i = 0; i < a.size() && in_order; ++i) in_order = t.Close(a[i], b[i], sensor);
  if (in_order) return true;
  thread_local std::vector<char> used_a, used_b;
  Pair(a, b, t, sensor, &used_a, &used_b);
  return std::all_of(used_a.begin(), used_a.end(), [](char c) { return c != 0; });
}

// How many unexplained measurements the exact filter charges the mode at `pose` (own noise-free
// observation `mode_obs`, tolerances t) under the observation z of a hypothesis: an observation in z
// the mode cannot associate, unless the mode predicts that landmark as maybe visible (it has a
// landmark with that ID where the observation puts it, near the range limit or the edge of the field
// of view), and a landmark the mode is certain to see (not marginal) that z lacks. Partnered
// observations cost at most a small innovation, which the fast model neglects.
int Unexplained(const std::vector<FastObs>& mode_obs, const Pose& pose, const std::vector<FastObs>& z,
                const Tolerance& t, const LandmarkSensor& sensor) {
  if (SameObservation(mode_obs, z, t, sensor)) return 0;  // the common case: a look-alike
  thread_local std::vector<char> used_z, used_m;
  Pair(z, mode_obs, t, sensor, &used_z, &used_m);
  const SensorParams& sp = sensor.params();
  int count = 0;
  for (std::size_t j = 0; j < mode_obs.size(); ++j)
    if (!used_m[j] && !t.Marginal(mode_obs[j], sp)) ++count;  // certain to be seen, not observed
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (used_z[i]) continue;
    if (!t.Marginal(z[i], sp)) {  // an observation the mode cannot explain
      ++count;
      continue;
    }
    double tol_r, tol_b;
    t.At(sensor, z[i].range_m, &tol_r, &tol_b);
    const double heading = pose[2] + z[i].bearing_rad;
    const Vec2 where = Position(pose) + z[i].range_m * Vec2(std::cos(heading), std::sin(heading));
    if (!sensor.HasLandmarkNear(where, z[i].id, tol_r + z[i].range_m * tol_b)) ++count;
  }
  return count;
}

// A covariance track: one EKF (predict, and update with its leader's own noise-free observation) that
// stands for every mode following it. Modes start on a shared track when their covariances are
// congruent (equal up to the rotation between their headings) and leave it, onto a copy, as soon as
// their observation differs from the leader's: congruent modes with congruent observations have
// congruent covariances, so one filter serves them all.
struct Track {
  Gaussian g;       // the leader's: mean on the leader's noise-free trajectory
  int leader = -1;  // lowest alive member
  Tolerance tol;
};

// A group of hypotheses whose noise-free observations have been the same at every step so far, and
// the modes that survive all of them (a superset of the group) with their log-weights.
struct Group {
  std::vector<int> hypotheses;
  std::vector<int> survivors;
  std::vector<double> log_weight;  // normalised: log of the survivor's weight in this group's belief
  double entropy = 0.0;            // of log_weight [nats]
  int first_change = -1;           // first step the group's survivors changed in number (-1: never)
  // kAvoidable: the survivor count and entropy of steps k - lookahead .. k, at index step % size.
  std::vector<int> count_ring;
  std::vector<double> entropy_ring;
};

// -sum p log p of normalised exp(log_weight) [nats] (log_weight need not be normalised).
double LogWeightEntropy(const std::vector<double>& log_weight) {
  if (log_weight.empty()) return 0.0;
  const double max_log = *std::max_element(log_weight.begin(), log_weight.end());
  double sum = 0.0;
  for (double lw : log_weight) sum += std::exp(lw - max_log);
  const double log_norm = max_log + std::log(sum);
  double h = 0.0;
  for (double lw : log_weight) {
    const double l = lw - log_norm;
    const double w = std::exp(l);
    if (w > 0.0) h -= w * l;
  }
  return h;
}

// Per-thread scratch of the fast model, reused across calls.
struct FastScratch {
  std::vector<Pose> pose;
  std::vector<char> free;
  std::vector<int> stepped;   // the step a mode was last advanced to
  std::vector<int> track_of;  // each mode's covariance track
  std::vector<std::vector<FastObs>> obs;
  std::vector<std::vector<int>> visible;  // landmark indices seen by each mode, sensor order
  std::vector<Track> tracks;
  std::vector<int> alive, track_members, member_begin, leaders, cluster_of;
  std::vector<double> weights;
  std::vector<char> keep, eligible;
  std::vector<Group> active, next_active;
};

// Which of the normalised log-weights `lw` (modes in belief order) survive GaussianMixture's pruning
// step under gmm.prune_rule: the belief's own selection (SelectBelowThreshold, SelectNegligibleModes) on
// the weights exp(lw), with `eligible` marking, for kUnexplained, the modes that have failed to explain a
// measurement (in the belief or in this rollout).
void PruneKeep(const std::vector<double>& lw, const GmmParams& gmm, std::vector<char>* keep,
               const std::vector<char>* eligible = nullptr) {
  const std::size_t n = lw.size();
  thread_local std::vector<double> w;
  w.resize(n);
  for (std::size_t p = 0; p < n; ++p) w[p] = std::exp(lw[p]);
  if (gmm.prune_rule == PruneRule::kPaper) {
    SelectBelowThreshold(w, gmm.delta_w, keep);
  } else {
    const bool only_eligible = gmm.prune_rule == PruneRule::kUnexplained && eligible;
    SelectNegligibleModes(w, 1.0, gmm.delta_w, gmm.prune_relative, gmm.prune_mass_budget,
                          only_eligible ? eligible : nullptr, gmm.prune_strong_relative, keep);
  }
  for (char& k : *keep) k = k ? 0 : 1;  // drop -> keep
}

// kNegligible: is any weight below the pruning limit (so that an update without charges may still
// prune)? `max_log` is the largest of the log-weights.
bool AnyBelowNegligibleLimit(const std::vector<double>& lw, double max_log, const GmmParams& gmm) {
  if (lw.size() <= 1) return false;
  const double log_limit = std::log(std::min(gmm.delta_w, gmm.prune_relative * std::exp(max_log)));
  for (double l : lw)
    if (l < log_limit) return true;
  return false;
}

Mat3 Turn(double angle) {
  Mat3 rot = Mat3::Identity();
  rot.topLeftCorner<2, 2>() << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return rot;
}

// Re-expresses a track's Gaussian for a congruent mode at `pose`.
Gaussian Congruent(const Gaussian& g, const Pose& pose) {
  Gaussian out = g;
  const double turn = WrapAngle(pose[2] - g.mean[2]);
  if (turn != 0.0) {
    const Mat3 rot = Turn(turn);
    out.cov = rot * g.cov * rot.transpose();
    Symmetrize(&out.cov);
  }
  out.mean = pose;
  return out;
}

bool CongruentCovariance(const Gaussian& a, const Gaussian& b) {
  const Gaussian turned = Congruent(a, b.mean);
  // Margins need the covariance to a few per cent; modes from one Algorithm 1 agree far better.
  return (turned.cov - b.cov).norm() <= 1e-3 * std::max(b.cov.norm(), 1e-300);
}

}  // namespace

void RolloutAllHypotheses(const GaussianMixture& belief, const std::vector<Control>& controls, const Models& models,
                          const GmmParams& gmm, const RolloutParams& params, RolloutResult* out) {
  const int n = static_cast<int>(belief.size());
  const int horizon = static_cast<int>(params.max_steps > 0 ? std::min<std::size_t>(controls.size(), params.max_steps)
                                                            : controls.size());
  if (params.collision_model == CollisionModel::kHypothesis)
    throw InputError("planner configuration", "rollout.collision_model",
                     "paper or avoidable with rollout.model = fast (hypothesis needs the exact model)");
  const bool avoidable = params.collision_model == CollisionModel::kAvoidable;
  const double entropy_before = WeightEntropy(belief);
  // Closes hypothesis `mode` at step `steps` with the group g's survivors, as RolloutPolicy ends.
  auto finish = [&](int mode, int steps, const Group* g, bool collided, bool robot_collided) {
    RolloutResult& r = out[mode];
    r = RolloutResult{};
    r.modes_before = n;
    r.entropy_before = entropy_before;
    r.steps = steps;
    r.modes_after = g ? static_cast<int>(g->survivors.size()) : n;
    r.entropy_after = g ? g->entropy : entropy_before;
    r.first_change_step = g ? g->first_change : -1;
    if (collided) {
      r.collision_step = steps;
      r.robot_collided = robot_collided;
      if (avoidable) {
        // Execution replans `lookahead_steps` before the collision: report the group of that step.
        const int seen = steps > params.lookahead_steps ? steps - params.lookahead_steps : 0;
        const std::size_t at = static_cast<std::size_t>(seen) % g->count_ring.size();
        r.modes_after = g->count_ring[at];
        r.entropy_after = g->entropy_ring[at];
        r.risk_collision = robot_collided && steps <= params.unprotected_steps;
      } else {
        r.risk_collision = robot_collided;
      }
      if (r.risk_collision || !avoidable) r.gain -= params.c_fail / static_cast<double>(steps);
    }
    r.gain += r.modes_before - r.modes_after;  // the exact rollout's order of operations
  };
  if (n <= 1 || horizon == 0) {
    for (int m = 0; m < n; ++m) finish(m, 0, nullptr, false, false);
    return;
  }

  const LandmarkSensor& sensor = *models.sensor;
  const SensorParams& sp = sensor.params();
  const UnicycleModel& motion = *models.motion;
  const MeasurementUpdateParams& mp = gmm.measurement;
  thread_local FastScratch s;
  s.pose.resize(n);
  s.free.resize(n);
  s.stepped.assign(n, 0);
  s.track_of.assign(n, -1);
  if (s.obs.size() < static_cast<std::size_t>(n)) s.obs.resize(n);
  if (s.visible.size() < static_cast<std::size_t>(n)) s.visible.resize(n);
  s.tracks.clear();
  for (int m = 0; m < n; ++m) {
    s.pose[m] = belief[m].g.mean;
    for (std::size_t t = 0; t < s.tracks.size() && s.track_of[m] < 0; ++t)
      if (CongruentCovariance(s.tracks[t].g, belief[m].g)) s.track_of[m] = static_cast<int>(t);
    if (s.track_of[m] < 0) {
      s.track_of[m] = static_cast<int>(s.tracks.size());
      s.tracks.push_back({belief[m].g, m, {}});
    }
  }
  s.active.clear();
  s.active.emplace_back();
  s.active[0].hypotheses.resize(n);
  for (int m = 0; m < n; ++m) s.active[0].hypotheses[m] = m;
  s.active[0].survivors = s.active[0].hypotheses;
  s.active[0].log_weight.resize(n);
  {
    double sum = 0.0;
    for (int m = 0; m < n; ++m) sum += belief[m].weight;
    for (int m = 0; m < n; ++m) s.active[0].log_weight[m] = std::log(belief[m].weight / sum);
  }
  s.active[0].entropy = entropy_before;
  // The ring holds steps k - lookahead .. k (step 0 included while k <= lookahead).
  const std::size_t ring =
      avoidable ? static_cast<std::size_t>(std::min(std::max(params.lookahead_steps, 0), horizon)) + 1 : 0;
  s.active[0].count_ring.assign(ring, n);
  s.active[0].entropy_ring.assign(ring, entropy_before);

  for (int k = 1; k <= horizon && !s.active.empty(); ++k) {
    const Control& u = controls[k - 1];
    // 1. Advance every mode some group still needs, once: noise-free mean, collision, observation.
    s.alive.clear();
    for (const Group& g : s.active)
      for (int m : g.survivors)
        if (s.stepped[m] != k) {
          s.stepped[m] = k;
          s.alive.push_back(m);
        }
    std::sort(s.alive.begin(), s.alive.end());
    for (int m : s.alive) {
      s.pose[m] = motion.Propagate(s.pose[m], u);
      s.free[m] = models.IsFree(s.pose[m]) ? 1 : 0;
      sensor.VisibleLandmarks(s.pose[m], &s.visible[m]);
      std::vector<FastObs>& z = s.obs[m];
      z.clear();
      for (int l : s.visible[m]) {
        const Vec2 h = LandmarkSensor::Measure(s.pose[m], sensor.landmarks()[l].position);
        z.push_back({sensor.landmarks()[l].id, h[0], h[1]});
      }
      std::sort(z.begin(), z.end(),
                [](const FastObs& a, const FastObs& b) { return a.id != b.id ? a.id < b.id : a.range_m < b.range_m; });
    }
    // 2. Covariance tracks: predict each live track for its (lowest alive) leader; members whose
    //    observation differs from the leader's leave it, clustered by observation, onto copies.
    const std::size_t n_tracks = s.tracks.size();
    s.member_begin.assign(n_tracks + 1, 0);
    for (int m : s.alive) ++s.member_begin[s.track_of[m] + 1];
    for (std::size_t t = 0; t < n_tracks; ++t) s.member_begin[t + 1] += s.member_begin[t];
    s.track_members.resize(s.alive.size());
    {
      std::vector<int>& fill = s.leaders;  // reused as a cursor per track
      fill.assign(s.member_begin.begin(), s.member_begin.end() - 1);
      for (int m : s.alive) s.track_members[fill[s.track_of[m]]++] = m;  // ascending within a track
    }
    for (std::size_t t = 0; t < n_tracks; ++t) {
      const int b = s.member_begin[t], e = s.member_begin[t + 1];
      if (b == e) continue;
      const int leader = s.track_members[b];
      EkfPredict(motion, u, &s.tracks[t].g);  // the mean follows the previous leader's trajectory
      s.tracks[t].leader = leader;
      s.tracks[t].g = Congruent(s.tracks[t].g, s.pose[leader]);
      s.tracks[t].tol = Tolerance(s.tracks[t].g, mp, params.agreement_sigmas);
      const Tolerance tol = s.tracks[t].tol;  // s.tracks grows below
      s.cluster_of.clear();                   // the tracks of the clusters that leave this one
      for (int p = b + 1; p < e; ++p) {
        const int m = s.track_members[p];
        if (SameObservation(s.obs[m], s.obs[leader], tol, sensor)) continue;
        std::size_t c = 0;
        while (c < s.cluster_of.size() &&
               !SameObservation(s.obs[m], s.obs[s.tracks[s.cluster_of[c]].leader], tol, sensor))
          ++c;
        if (c == s.cluster_of.size()) {
          s.cluster_of.push_back(static_cast<int>(s.tracks.size()));
          Track split{Congruent(s.tracks[t].g, s.pose[m]), m, tol};
          s.tracks.push_back(split);
        }
        s.track_of[m] = s.cluster_of[c];
      }
    }
    // 3. Split every group of hypotheses by observation; the survivors of a sub-group are the modes
    //    of its parent's survivors that survive the sub-group's observation.
    s.next_active.clear();
    for (Group& g : s.active) {
      s.leaders.clear();
      s.cluster_of.resize(g.hypotheses.size());
      for (std::size_t p = 0; p < g.hypotheses.size(); ++p) {
        const int h = g.hypotheses[p];
        std::size_t sub = 0;
        while (sub < s.leaders.size() &&
               !SameObservation(s.obs[h], s.obs[s.leaders[sub]], s.tracks[s.track_of[s.leaders[sub]]].tol, sensor))
          ++sub;
        if (sub == s.leaders.size()) s.leaders.push_back(h);
        s.cluster_of[p] = static_cast<int>(sub);
      }
      for (std::size_t sub = 0; sub < s.leaders.size(); ++sub) {
        const std::vector<FastObs>& z = s.obs[s.leaders[sub]];
        Group next;
        for (std::size_t p = 0; p < g.hypotheses.size(); ++p)
          if (s.cluster_of[p] == static_cast<int>(sub)) next.hypotheses.push_back(g.hypotheses[p]);
        // Eq. 2 with the unexplained measurements' D^2 (the rest neglected), normalised, then the
        // pruning of GaussianMixture::Update by GmmParams::prune_rule (PruneKeep).
        s.weights.resize(g.survivors.size());
        double max_log = -std::numeric_limits<double>::infinity();
        bool any_charged = false;
        s.eligible.resize(g.survivors.size());
        for (std::size_t p = 0; p < g.survivors.size(); ++p) {
          const int m = g.survivors[p];
          const int charged = Unexplained(s.obs[m], s.pose[m], z, s.tracks[s.track_of[m]].tol, sensor);
          any_charged = any_charged || charged > 0;
          // kUnexplained may prune a mode that has failed to explain a measurement, in the belief or now
          // (a mode charged at an earlier step of the rollout but kept by the mass budget is not
          // tracked: the rollout may keep it longer than the filter would).
          s.eligible[p] = belief[m].unexplained > 0 || charged > 0;
          s.weights[p] = g.log_weight[p] - 0.5 * mp.unmatched_mahalanobis_sq * charged;
          max_log = std::max(max_log, s.weights[p]);
        }
        // Nothing charged: the weights stay as they are, and so do the survivors unless a light
        // mode that the negligible rule's mass budget kept last step may go now.
        const bool prune =
            any_charged || (gmm.prune_rule != PruneRule::kPaper && AnyBelowNegligibleLimit(g.log_weight, max_log, gmm));
        if (!prune) {
          next.survivors = g.survivors;
          next.log_weight = g.log_weight;
        } else {
          double sum = 0.0;
          for (std::size_t p = 0; p < g.survivors.size(); ++p) sum += std::exp(s.weights[p] - max_log);
          const double log_norm = max_log + std::log(sum);
          for (double& lw : s.weights) lw -= log_norm;
          PruneKeep(s.weights, gmm, &s.keep, &s.eligible);
          for (std::size_t p = 0; p < g.survivors.size(); ++p)
            if (s.keep[p]) {
              next.survivors.push_back(g.survivors[p]);
              next.log_weight.push_back(s.weights[p]);
            }
        }
        const int size = static_cast<int>(next.survivors.size());
        const bool changed = next.survivors.size() != g.survivors.size();
        if (changed) {  // renormalise after pruning
          double kept = 0.0;
          for (double lw : next.log_weight) kept += std::exp(lw);
          for (double& lw : next.log_weight) lw -= std::log(kept);
        }
        next.entropy = prune ? LogWeightEntropy(next.log_weight) : g.entropy;
        next.first_change = g.first_change < 0 && changed ? k : g.first_change;
        if (avoidable) {
          next.count_ring = g.count_ring;
          next.entropy_ring = g.entropy_ring;
          next.count_ring[static_cast<std::size_t>(k) % ring] = size;
          next.entropy_ring[static_cast<std::size_t>(k) % ring] = next.entropy;
        }
        bool collided = false;
        for (int m : next.survivors) collided = collided || !s.free[m];
        for (int h : next.hypotheses) collided = collided || !s.free[h];
        if (collided) {
          for (int h : next.hypotheses) finish(h, k, &next, true, !s.free[h]);
        } else if (size == 1 || k == horizon) {
          for (int h : next.hypotheses) finish(h, k, &next, false, false);
        } else {
          s.next_active.push_back(std::move(next));
        }
      }
    }
    std::swap(s.active, s.next_active);
    // 4. Update the live tracks with their leaders' own observations (zero innovation: the mean
    //    stays on the noise-free trajectory, the covariance shrinks as the exact filter's does). A
    //    marginal landmark is left out: a surviving mode is updated with it only when the hypothesis
    //    sees it too, and it is the surviving modes whose margins the track stands for.
    for (Track& track : s.tracks) {
      if (track.leader < 0 || s.stepped[track.leader] != k) continue;
      for (int l : s.visible[track.leader]) {
        const Vec2& lp = sensor.landmarks()[l].position;
        const Vec2 h = LandmarkSensor::Measure(track.g.mean, lp);
        if (track.tol.Marginal({sensor.landmarks()[l].id, h[0], h[1]}, sp)) continue;
        EkfUpdateLandmark(sensor, lp, h, &track.g);
      }
      track.g.mean = s.pose[track.leader];
    }
  }
}

void ValidateRolloutParams(const RolloutParams& params) {
  if (params.model != "exact" && params.model != "fast")
    throw InputError("planner configuration", "rollout.model", "expected exact or fast, got '" + params.model + "'");
  if (params.model == "fast" && params.collision_model == CollisionModel::kHypothesis)
    throw InputError("planner configuration", "rollout.collision_model",
                     "paper or avoidable with rollout.model = fast (hypothesis needs the exact model)");
}

const ParamDecls<RolloutParams>& RolloutParamDecls() {
  static const ParamDecls<RolloutParams> decls = [] {
    ParamDecls<RolloutParams> d;
    // --- Algorithm 6 ---
    d.Real("c_fail", "", 0, 1e300, "collision penalty of Algorithm 6 (charged c_fail / k)", &RolloutParams::c_fail);
    d.Int("max_steps", "steps", 0, 10000000, "rollout horizon (0: the whole policy)", &RolloutParams::max_steps);
    d.Choice("model", {"exact", "fast"},
             "exact: every mode's filter per (policy, hypothesis); fast: observation agreement classes per "
             "policy, modes^2 instead of modes^3, with collision_model paper or avoidable (planning/rollout.hpp)",
             &RolloutParams::model);
    d.Real("agreement_sigmas", "", 0, 1e3,
           "fast model: observations agree within this many sensor sigmas in range and bearing",
           &RolloutParams::agreement_sigmas);
    d.Enum<CollisionModel>(
        "collision_model",
        {{"avoidable", CollisionModel::kAvoidable},
         {"paper", CollisionModel::kPaper},
         {"hypothesis", CollisionModel::kHypothesis}},
        "avoidable: stop where the receding horizon replans, charge only collisions it could not avoid; paper: any "
        "mode collides -> -c_fail / k; hypothesis: only the hypothesised robot collides, other modes driven into "
        "obstacles are removed",
        &RolloutParams::collision_model);
    return d;
  }();
  return decls;
}

}  // namespace m3p
