#include "m3p/planning/rollout.hpp"

namespace m3p {

RolloutResult RolloutPolicy(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t hypothesis,
                            const Models& models, const GmmParams& gmm, const RolloutParams& params) {
  RolloutResult r;
  r.modes_before = static_cast<int>(belief.size());
  GaussianMixture b = belief;
  Pose x = belief[hypothesis].g.mean;
  thread_local std::vector<LandmarkObservation> z;
  const double dt = models.motion->params().dt_s;
  const std::size_t n =
      params.max_steps > 0 ? std::min<std::size_t>(controls.size(), params.max_steps) : controls.size();
  for (std::size_t k = 1; k <= n && b.size() > 1; ++k) {
    const Control& u = controls[k - 1];
    x = models.motion->Propagate(x, u);
    models.sensor->Observe(x, &z);
    b.Predict(*models.motion, u);
    b.Update(*models.sensor, z, gmm, dt);
    r.steps = static_cast<int>(k);
    bool collided = !models.IsFree(x);
    for (std::size_t m = 0; m < b.size() && !collided; ++m) collided = !models.IsFree(b[m].g.mean);
    if (collided) {
      r.collision_step = static_cast<int>(k);
      r.gain -= params.c_fail / static_cast<double>(k);
      break;
    }
  }
  r.modes_after = static_cast<int>(b.size());
  r.gain += r.modes_before - r.modes_after;
  return r;
}

}  // namespace m3p
