#pragma once
// Algorithm 6: the expected information gain of a policy if the robot were at a given mode.
//
// A rollout is a pure function of (belief, policy, hypothesised true mode, models): the hypothesised
// robot starts at mu_i and follows the most-likely (noise-free) trajectory x_{k+1} = f(x_k, u_k, 0);
// every mode's EKF and weight are propagated with u_k and the hypothesis' most-likely observation
// z_{k+1} = h(x_{k+1}, 0), exactly as the real belief would be (GaussianMixture::Predict/Update). If
// the hypothesised robot or any surviving mode collides at step k, the gain is charged c_fail / k
// and the rollout stops. The gain is n_0 - n_T, the reduction in the number of modes (the paper
// prints n_T - n_0, which would reward keeping modes; its text defines the gain as the reduction).
// The rollout also stops once a single mode is left (nothing more can be gained), or after
// max_steps when set.

#include <cstddef>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct RolloutParams {
  double c_fail = 1e6;
  int max_steps = 0;  ///< 0: the whole policy
};

struct RolloutResult {
  double gain = 0.0;        ///< Delta I_ij
  int modes_before = 0;     ///< n_0
  int modes_after = 0;      ///< n_T
  int steps = 0;            ///< steps simulated
  int collision_step = -1;  ///< k of the first collision, -1 if none
};

RolloutResult RolloutPolicy(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t hypothesis,
                            const Models& models, const GmmParams& gmm, const RolloutParams& params);

}  // namespace m3p
