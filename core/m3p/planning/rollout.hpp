#pragma once
// Algorithm 6: the expected information gain of a policy if the robot were at a given mode.
//
// The exact rollout (RolloutPolicy, the reference) is a pure function of (belief, policy,
// hypothesised true mode, models): the hypothesised robot starts at mu_i and follows the most-likely
// (noise-free) trajectory x_{k+1} = f(x_k, u_k, 0); every mode's EKF and weight are propagated with
// u_k and the hypothesis' most-likely observation z_{k+1} = h(x_{k+1}, 0), exactly as the real belief
// would be (GaussianMixture::Predict/Update). If the hypothesised robot or any surviving mode collides
// at step k, the gain is charged c_fail / k and the rollout stops. The gain is n_0 - n_T, the
// reduction in the number of modes (the paper prints n_T - n_0, which would reward keeping modes; its
// text defines the gain as the reduction). The rollout also stops once a single mode is left
// (nothing more can be gained), or after max_steps when set. One exact rollout updates every mode at
// every step, so the candidate x hypothesis matrix costs modes^3 x steps.
//
// The fast model (RolloutAllHypotheses, RolloutParams::model = "fast") computes the same fields for
// every hypothesis of one policy at once, in modes x steps work per policy (modes^2 x steps for the
// matrix). It rests on two facts of the exact rollout under most-likely observations:
//   1. a mode whose noise-free observation h(x^m_k, 0) equals the hypothesis' z_k keeps its mean on
//      its own noise-free trajectory x^m_k (zero innovation), gets D^2 = 0 and gamma = 1, so its
//      weight only grows by renormalisation;
//   2. a mode whose observation differs (a landmark ID seen by one and not the other, or seen at a
//      different place) is charged an unexplained measurement (D^2 >= 13.82) and drops below delta_w
//      in the same step.
// So the modes that survive hypothesis i up to step k are those whose noise-free observations agreed
// with i's at every step so far: the class of i in the partition of the modes by observation
// signature, refined step by step. The fast model propagates each mode's mean noise-free, computes its
// exact observation once per step, refines the partition (observations agree when they hold the same
// IDs with ranges and bearings within `agreement_sigmas` sensor standard deviations), and closes a
// class when it is down to one mode, when one of its members collides (the exact rollout's collision
// check runs over the hypothesis and the surviving modes, which are the class), or at the end of the
// policy. Where fact 2 fails (a mismatch small enough to survive one update, a disagreeing mode heavy
// enough to stay above delta_w, two modes merging) the two models differ; the agreement with the
// exact model is measured on a corpus of beliefs (tests/rollout_test.cpp, profiles/ALGORITHMS.md).

#include <cstddef>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct RolloutParams {
  double c_fail = 1e6;
  int max_steps = 0;              ///< 0: the whole policy
  std::string model = "exact";    ///< "exact": RolloutPolicy per pair; "fast": RolloutAllHypotheses per policy
  double agreement_sigmas = 1.0;  ///< fast: observations agree within this many innovation sigmas
};

struct RolloutResult {
  double gain = 0.0;        ///< Delta I_ij
  int modes_before = 0;     ///< n_0
  int modes_after = 0;      ///< n_T
  int steps = 0;            ///< steps simulated
  int collision_step = -1;  ///< k of the first collision, -1 if none
};

/// The exact rollout of `controls` under hypothesis `hypothesis` (the reference).
RolloutResult RolloutPolicy(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t hypothesis,
                            const Models& models, const GmmParams& gmm, const RolloutParams& params);

/// The fast model: out[i] for every hypothesis i of the belief (out must hold belief.size() results).
/// Pure; safe to call concurrently.
void RolloutAllHypotheses(const GaussianMixture& belief, const std::vector<Control>& controls, const Models& models,
                          const GmmParams& gmm, const RolloutParams& params, RolloutResult* out);

}  // namespace m3p
