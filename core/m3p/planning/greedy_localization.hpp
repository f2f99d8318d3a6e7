#pragma once
// The active-localization baselines a reviewer of the field expects (issue 21), each a RecoveryPlanner
// (planning/decision.hpp) registered in sim/registry.cpp, on the same robot, sensors, step limits and
// risk bound as NBM3P:
//
//   random_walk          the naive random policy: an exploratory motion (planning/exploration.hpp: turn
//                        in place, then drive) drawn uniformly among those whose collision risk is within
//                        exploration.max_collision_risk, from the stream (seed, kBaseline, replan, 1).
//   nearest_informative  greedy localization (Mudgal, Tovey and Koenig 2004): go to the nearest place,
//                        by path length, where at least two hypotheses would be told apart; repeat.
//   entropy_greedy       active Markov localization (Burgard, Fox and Thrun 1997): among the local
//                        motions, the one that minimises the expected entropy of the belief after it
//                        plus travel_cost_per_m x its length, the expectation over the hypotheses as
//                        possible truths, with their weights.
//
// "Places" and "local motions" are the nodes of the hypothesis-relative search (planning/local_search.hpp):
// every hypothesis follows the same path in the robot's frame, so a place is a pose relative to the
// robot, reached by turns in place and drives on an 8-connected lattice, and what tells hypotheses
// apart is what each would be certain to see on the way (or, with a bumper, where it would bump).
// Where the papers leave a choice open (profiles/ALGORITHMS.md, "The baselines"): Mudgal et al. and
// Burgard et al. plan on a grid of the map with the hypotheses known; here the grid is the robot's own
// frame (the same thing under rigid motion) and it is bounded (local_search.radius_m); when no node in
// reach tells anything apart, both drive to the farthest node reached when the search was cut short by
// its budget (the next search sees new places), and otherwise the recovery ends "unsolvable"
// (no_admissible_motion): no admissible path within the radius tells the hypotheses apart.
// The policy is executed until a hypothesis is ruled out or it is used up (the loop's NBM3P rules of
// replanning); the hypotheses it accepted to drive into obstacles are the look-ahead's accepted modes.

#include "m3p/planning/decision.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/planning/local_search.hpp"

namespace m3p {

struct EntropyGreedyParams {
  /// Weight of the travel in the objective [nats per metre]: Burgard et al.'s cost of an action. At
  /// the default, 10 m of travel are worth 0.2 nats, a ninth of what telling six equal modes apart is.
  double travel_cost_per_m = 0.02;
};
const ParamDecls<EntropyGreedyParams>& EntropyGreedyParamDecls();

/// What the greedy baselines share: the search, the risk bound, the filter's margins, the bumper.
struct GreedyLocalizationParams {
  LocalSearchParams search;
  MeasurementUpdateParams measurement;
  double max_collision_risk = 0.05;  ///< exploration.max_collision_risk
  bool bump_sensing = false;
};

class NearestInformativePlanner final : public RecoveryPlanner {
 public:
  explicit NearestInformativePlanner(GreedyLocalizationParams p) : p_(std::move(p)) {}
  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

 private:
  GreedyLocalizationParams p_;
};

class EntropyGreedyPlanner final : public RecoveryPlanner {
 public:
  EntropyGreedyPlanner(GreedyLocalizationParams p, EntropyGreedyParams e) : p_(std::move(p)), e_(e) {}
  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

 private:
  GreedyLocalizationParams p_;
  EntropyGreedyParams e_;
};

class RandomWalkPlanner final : public RecoveryPlanner {
 public:
  RandomWalkPlanner(ExplorationParams exploration, MeasurementUpdateParams measurement)
      : xp_(std::move(exploration)), mp_(measurement) {}
  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

 private:
  ExplorationParams xp_;
  MeasurementUpdateParams mp_;
};

}  // namespace m3p
