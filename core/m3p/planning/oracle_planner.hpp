#pragma once
// The `oracle` planner: the witness of the optimal bound (planning/oracle.hpp). It CHEATS: it is told
// the true pose (TruthInformedPlanner, planning/decision.hpp) and drives the path that contradicts every
// wrong hypothesis soonest. It is there to check that the bound and the sensor model agree (it should
// localize in about the bound's distance), not as a baseline to beat.
//
// At every decision: the wrong modes are the belief's modes outside the correctness tolerances of the
// truth (WrongModes), their means at this moment the hypotheses, the truth where it is now; the oracle
// is computed afresh (so a decision is a function of its arguments, and noise or a belief that has not
// pruned yet is accounted for) and the robot drives its path: the exact group Steiner path when there is
// one, else the path to the nearest state that contradicts some mode (greedy, beyond max_exact_modes).
// A path that ends in a bump drives into the obstacle (the bumper stops it) and the loop decides again.
// The wrong modes' foreseen collisions are accepted (Decision::accepted): the path means to contradict
// them by the constraint. When the oracle finds no path (every contradiction is here, yet the belief
// kept the modes: the bound's rule is more permissive than the belief's margins and estimation
// errors), it decides as nearest_informative does (planning/greedy_localization.hpp) with the default
// local search, and says so in the record (kind "oracle_fallback").

#include "m3p/planning/decision.hpp"
#include "m3p/planning/greedy_localization.hpp"
#include "m3p/planning/oracle.hpp"

namespace m3p {

struct OraclePlannerParams {
  OracleParams oracle;
  OracleRules rules;
  double correct_position_m = 0.5;   ///< execution.correct_position_m: a mode this close to the truth ...
  double correct_heading_rad = 0.3;  ///< ... is right
  GreedyLocalizationParams fallback;
};

class OraclePlanner final : public TruthInformedPlanner {
 public:
  explicit OraclePlanner(OraclePlannerParams p) : p_(std::move(p)) {}
  Decision DecideKnowingTruth(const Belief& belief, const PlanningContext& ctx, const DecisionState& state,
                              const Pose& truth) const override;

 private:
  OraclePlannerParams p_;
};

/// The controls that drive the robot from `start` along the oracle path (relative waypoints; turns in
/// place, then straight drives, collinear steps merged); a bump waypoint is driven toward, and nothing
/// follows it.
std::vector<Control> OraclePathControls(const Pose& start, const std::vector<OracleWaypoint>& path,
                                        const UnicycleParams& motion);

}  // namespace m3p
