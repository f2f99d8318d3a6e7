#pragma once
// Algorithm 6: the expected information gain of a policy if the robot were at a given mode.
//
// A rollout is a pure function of (belief, policy, hypothesised true mode, models): the hypothesised
// robot starts at mu_i and follows the most-likely (noise-free) trajectory x_{k+1} = f(x_k, u_k, 0);
// every mode's EKF and weight are propagated with u_k and the hypothesis' most-likely observation
// z_{k+1} = h(x_{k+1}, 0), exactly as the real belief would be (GaussianMixture::Predict/Update).
// The gain is n_0 - n_T, the reduction in the number of modes (the paper prints n_T - n_0, which would
// reward keeping modes; its text defines the gain as the reduction). The rollout stops once a single
// mode is left (nothing more can be gained), or after max_steps when set.
//
// Collisions (CollisionModel):
//   - kPaper: if the hypothesised robot or any surviving mode collides at step k, the gain is charged
//     c_fail / k and the rollout stops (Algorithm 6 as printed).
//   - kAvoidable: a penalty only for collisions the receding horizon could not avoid. Execution
//     (Algorithm 3) looks `lookahead_steps` ahead along the policy for every surviving mode and
//     replans before any of them collides, from the `unprotected_steps`-th step after a replan on. So
//     when a surviving mode collides at step k the rollout stops and counts only what was learnt by
//     step k - lookahead_steps (execution replans there); the collision is charged c_fail / k, and
//     counts as the policy's risk (`risk_collision`), only when the hypothesised robot itself
//     collides before the look-ahead could see it (k <= unprotected_steps + lookahead_steps - 1 ...
//     conservatively k <= unprotected_steps).
//   - kHypothesis: only the hypothesised robot's collision is a collision (charged c_fail / k, the
//     rollout stops, `robot_collided`). A *other* mode whose mean the policy drives into an obstacle
//     is removed, as the real belief removes it (GaussianMixture::RemoveImpossible): if the robot is
//     at mode i and does not hit anything, the modes that would have hit something are impossible.
//     This is the constraint information of the paper's Proposition 1 ("if it cannot be applied, then
//     we immediately know that the robot is not at mode i*"), counted as gain, and the risk of the
//     policy is the weight of the hypotheses whose own robot collides (see Nbm3pPlanner).
//
// Besides the mode count the rollout reports the entropy of the weights before and after (nats), a
// finer information measure: it moves when the observations favour some modes without removing any.
//
// Two models compute these results. The exact one (RolloutPolicy, the reference) runs every mode's
// filter for one (policy, hypothesis) pair, so one rollout updates every mode at every step and the
// candidate x hypothesis matrix costs modes^3 x steps.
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
// policy. The weights' entropy is that of the class's log-weights (renormalised after each prune),
// which neglects the small innovations of agreeing observations; first_change_step is the first step
// the class lost a member.
//
// Collision models of the fast model: kPaper and kAvoidable as above (kAvoidable keeps each class's
// mode count and entropy of the last lookahead_steps + 1 steps, so it reports what was learnt where
// execution replans, and charges and flags only the hypothesis' own collision within
// unprotected_steps). kHypothesis is refused (InputError on rollout.collision_model, checked by
// ValidateRolloutParams when the planner is built): removing a mode whose robot disk collides needs
// that mode's post-update covariance (GmmParams::impossible_rule = robot_disk), which a class shares
// only approximately, and a removal changes which modes survive, so the fast model cannot reproduce it.
//
// Where fact 2 fails (a mismatch small enough to survive one update, a disagreeing mode heavy enough
// to stay above delta_w, two modes merging) the two models differ; the agreement with the exact model
// is measured on a corpus of beliefs (tests/scaling_test.cpp, profiles/ALGORITHMS.md).

#include <cstddef>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

enum class CollisionModel {
  kPaper,       ///< any mode in collision: -c_fail / k, stop (Algorithm 6 as printed)
  kAvoidable,   ///< stop where the receding horizon would replan; charge only unavoidable collisions
  kHypothesis,  ///< only the hypothesised robot collides; other modes driven into obstacles are removed
};

struct RolloutParams {
  double c_fail = 1e6;
  int max_steps = 0;  ///< 0: the whole policy
  CollisionModel collision_model = CollisionModel::kAvoidable;
  // What the rollouts know of execution; MakeMultiModalPlanner copies them from ExecutionParams.
  int lookahead_steps = 10;             ///< kAvoidable: the execution's look-ahead ...
  int unprotected_steps = 10;           ///< ... and the steps after a replan before it runs
  bool remove_impossible_modes = true;  ///< kHypothesis: remove impossible modes (GmmParams::impossible_rule)
  /// "exact": RolloutPolicy per pair; "fast": RolloutAllHypotheses per policy (not with kHypothesis)
  std::string model = "exact";
  double agreement_sigmas = 1.0;  ///< fast: observations agree within this many innovation sigmas
};

/// The fields of RolloutParams as parameters (sim/params.cpp mounts them as "rollout.*").
const ParamDecls<RolloutParams>& RolloutParamDecls();

struct RolloutResult {
  double gain = 0.0;            ///< Delta I_ij (mode count reduction minus the collision charge)
  int modes_before = 0;         ///< n_0
  int modes_after = 0;          ///< n_T
  double entropy_before = 0.0;  ///< -sum w log w at the start [nats]
  double entropy_after = 0.0;   ///< ... at the end
  int steps = 0;                ///< steps simulated
  int collision_step = -1;      ///< k of the first collision that stopped the rollout, -1 if none
  bool robot_collided = false;  ///< the hypothesised robot itself collided
  bool risk_collision = false;  ///< ... and the collision counts as the policy's risk (see CollisionModel)
  int first_change_step = -1;   ///< first step at which the number of modes changed (-1: never)
};

/// -sum_i w_i log w_i of the (normalised) weights [nats].
double WeightEntropy(const GaussianMixture& belief);

/// The exact rollout of `controls` under hypothesis `hypothesis` (the reference).
RolloutResult RolloutPolicy(const GaussianMixture& belief, const std::vector<Control>& controls, std::size_t hypothesis,
                            const Models& models, const GmmParams& gmm, const RolloutParams& params);

/// The fast model: out[i] for every hypothesis i of the belief (out must hold belief.size() results).
/// Pure; safe to call concurrently.
void RolloutAllHypotheses(const GaussianMixture& belief, const std::vector<Control>& controls, const Models& models,
                          const GmmParams& gmm, const RolloutParams& params, RolloutResult* out);

/// Refuses what no rollout model computes: a model other than exact or fast, and the fast model with
/// CollisionModel::kHypothesis (InputError on rollout.model / rollout.collision_model).
void ValidateRolloutParams(const RolloutParams& params);

}  // namespace m3p
