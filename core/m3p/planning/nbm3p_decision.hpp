#pragma once
// The decision procedure NBM3P and the random policy share (Algorithm 3, lines 3-4, with m3p's
// additions; profiles/ALGORITHMS.md): for a belief of at most exploration.max_planning_modes
// hypotheses,
//   1. a target per hypothesis (MultiModalPlanner::SelectTargets: Algorithm 4 or the distinguishing
//      targets), then candidates and their rollouts pipelined (PlanAndChoose: RRT*, post-processing,
//      Algorithm 6 for every candidate x hypothesis) and the choice (Algorithm 5);
//   2. nothing informative within the risk bound: once more with fallback_targets_per_mode targets
//      per hypothesis;
//   3. still nothing: when every hypothesis has an indistinguishable twin (and the robot has no bumper)
//      the recovery is unsolvable ("indistinguishable"); otherwise an exploratory motion chosen on the
//      belief itself (planning/exploration.hpp).
// A larger belief explores first. A planner whose rule's choice stands (NBM3P with the paper's
// selection: final_choice) skips 2 and 3. No admissible exploratory motion: "no_admissible_motion"
// (or "indistinguishable" with a bumper, when the twins rule holds); no candidate at all without
// exploration: "no_candidates".

#include <memory>

#include "m3p/planning/decision.hpp"
#include "m3p/planning/distinguishing_targets.hpp"
#include "m3p/planning/exploration.hpp"

namespace m3p {

struct Nbm3pDecisionParams {
  ExplorationParams exploration;        ///< with bump_sensing as the robot has it
  MeasurementUpdateParams measurement;  ///< the filter's association (exploration's signatures)
  DistinguishParams distinguish;        ///< the twins rule (NoModeCanBeSingledOut)
  int targets_per_mode = 1;             ///< Nbm3pParams::targets_per_mode
  int fallback_targets_per_mode = 3;    ///< ExecutionParams::fallback_targets_per_mode (0: none)
  bool bump_sensing = false;            ///< the robot has a bumper
  bool final_choice = false;            ///< the selection rule's choice stands (no fallback, no exploration)
};

class CandidatePolicyPlanner final : public RecoveryPlanner {
 public:
  CandidatePolicyPlanner(std::unique_ptr<MultiModalPlanner> planner, Nbm3pDecisionParams params)
      : planner_(std::move(planner)), p_(std::move(params)) {}
  const MultiModalPlanner& planner() const { return *planner_; }
  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

 private:
  std::unique_ptr<MultiModalPlanner> planner_;
  Nbm3pDecisionParams p_;
};

}  // namespace m3p
