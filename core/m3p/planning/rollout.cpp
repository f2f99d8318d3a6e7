#include "m3p/planning/rollout.hpp"

#include <cmath>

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

}  // namespace m3p
