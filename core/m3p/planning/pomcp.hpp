#pragma once
// POMCP (Silver and Veness, "Monte-Carlo Planning in Large POMDPs", NIPS 2010) as a recovery planner
// (issue 21): Monte-Carlo tree search over histories of actions and observations, UCB1 in the tree, a
// random rollout below it, the root's states sampled from the belief.
//
// The POMDP m3p solves at a decision (profiles/ALGORITHMS.md, "The baselines: POMCP"):
//   - state: which hypothesis is the truth (index i of the belief's hypotheses, drawn with their
//     weights) and where it is. The hypotheses move rigidly with the robot under the same controls
//     (the unicycle's noise-free motion is body-frame), so after a history every hypothesis still in
//     play has one pose, and a tree node stores those poses: the simulator is the noise-free robot;
//   - actions: the exploratory primitives (planning/exploration.hpp: turn in place by one of
//     exploration.turns_rad, then drive one of its drives, the longest doubled up to max_drive_m), and
//     up to macro_actions macro-actions: the paths to the nearest places where two hypotheses would
//     be told apart (planning/local_search.hpp, at least macro_spacing_m apart), as control sequences
//     in the robot's frame, usable at every depth (every hypothesis follows them rigidly). Without
//     them POMCP is myopic here: the paper pose's first informative place is 15-30 m away, beyond
//     what a tree of short primitives and random rollouts reaches within its budget (measured: 6000
//     steps without localizing at the paper pose, seed 1);
//   - observation: what the truth is certain to see at the primitive's checkpoints and, with a
//     bumper, the step at which it bumps (the exploration signature: the filter's own visibility test);
//   - reward: minus cost_per_m per metre driven and cost_per_action per primitive; plus
//     localization_reward when the history leaves one hypothesis, and elimination_reward x the weight
//     of the hypotheses a step rules out (Silver and Veness reward only the goal; the shaping is m3p's
//     choice, off with elimination_reward = 0, because the paper pose's first informative place is
//     tens of metres, many primitives, away: a goal-only reward beyond the tree's depth is zero on every
//     branch); without a bumper a collision of the truth ends the simulation with -collision_penalty.
//     Discount `discount` per primitive.
// The belief at a tree node is exact: the hypotheses consistent with its history (POMCP's particle
// sets, here the hypotheses themselves), so no particle reinvigoration is needed; the tree is built
// anew at every decision (the loop replans after every primitive) rather than kept across decisions.
//
// Budget and determinism: `simulations` per decision, split over `trees` independent trees (root
// parallelisation, Chaslot et al. 2008) run through the executor, each from its own random stream
// (seed, kBaseline, replan, 2, tree), merged in tree order (visits and value sums per root action):
// the same decision at any thread count. The root's actions are those within the loop's risk bound
// (exploration.max_collision_risk over the hypotheses' weights, as every planner); the chosen one has
// the highest merged mean value (ties: more visits, then the primitive order). Beliefs of more than
// max_hypotheses hypotheses keep the heaviest ones as the POMDP's states (the cost of a node expansion
// is linear in the hypotheses in play).

#include <cstddef>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/decision.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/planning/local_search.hpp"

namespace m3p {

struct PomcpParams {
  int simulations = 2000;        ///< simulations per decision, over all trees
  int trees = 4;                 ///< independent trees (root parallelisation)
  int max_depth = 12;            ///< primitives per simulation, tree and rollout together
  double ucb_c = 20.0;           ///< UCB1 exploration constant (reward units)
  double discount = 0.98;        ///< per primitive
  double localization_reward = 100.0;
  double elimination_reward = 50.0;  ///< per unit of hypothesis weight ruled out
  double cost_per_m = 1.0;           ///< per metre driven
  double cost_per_action = 0.2;      ///< per primitive (turning in place is not free)
  double collision_penalty = 100.0;  ///< without a bumper
  int max_hypotheses = 128;          ///< the heaviest hypotheses the POMDP keeps as states
  /// The longest drive of a primitive: exploration.drives_m, the longest doubled up to this.
  double max_drive_m = 4.0;
  /// The rollout policy's preference for driving straight on (Silver and Veness' "preferred actions"
  /// in their rollouts; a uniform random walk rarely leaves a corridor within the depth).
  double rollout_straight = 0.75;
  /// Macro-actions besides the primitives: drives to the nearest places (by path length, at least
  /// macro_spacing_m apart) where two hypotheses would be told apart, from the hypothesis-relative
  /// search of planning/local_search.hpp (He, Brunskill and Roy 2010's macro-actions for POMDPs).
  int macro_actions = 4;
  double macro_spacing_m = 2.0;
};

/// The fields of PomcpParams as parameters (sim/params.cpp mounts them as "pomcp.*").
const ParamDecls<PomcpParams>& PomcpParamDecls();

class PomcpPlanner final : public RecoveryPlanner {
 public:
  /// `exploration`: the primitives, the risk bound, the bumper (bump_sensing), the clearance;
  /// `measurement`: the filter's visibility margins.
  /// `search`: the macro-actions' hypothesis-relative search.
  PomcpPlanner(PomcpParams p, ExplorationParams exploration, MeasurementUpdateParams measurement,
               LocalSearchParams search)
      : p_(p), xp_(std::move(exploration)), mp_(measurement), search_(search) {}
  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

 private:
  PomcpParams p_;
  ExplorationParams xp_;
  MeasurementUpdateParams mp_;
  LocalSearchParams search_;
};

}  // namespace m3p
