#pragma once
// The registered parts of a recovery: planners and beliefs, each a name, a one-line doc and a
// factory. `m3p params` lists them, studies and `m3p run --planner` find them by name, and the
// configuration's `planner` and `belief` are validated against them once, when they are set
// (sim/params.hpp); at use they are looked up here, never compared by string.
//
// A planner also declares the parameters it reads (prefixes of dotted names, e.g. "rrt." or
// "execution.fallback_targets_per_mode"), and so does a belief: a parameter that neither the chosen
// planner, nor the chosen belief, nor the loop reads is refused when set (ParamApplies, sim/params.hpp).
// How to add a planner or a belief: profiles/EXTENDING.md.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "m3p/belief/belief.hpp"
#include "m3p/planning/decision.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p {

class RecoveryWorld;

struct PlannerRegistration {
  std::string name;
  std::string doc;                 ///< one line
  std::string reference;           ///< where the algorithm comes from
  std::vector<std::string> reads;  ///< parameter names or prefixes ("rrt.") it reads
  std::function<std::unique_ptr<RecoveryPlanner>(const PlannerConfig&)> make;
};

struct BeliefRegistration {
  std::string name;
  std::string doc;
  std::vector<std::string> reads;
  std::function<std::unique_ptr<Belief>(const RecoveryWorld&, const PlannerConfig&, std::uint64_t seed)> make;
};

/// Every planner, in the documented order.
const std::vector<PlannerRegistration>& RegisteredPlanners();
/// Every belief, in the documented order.
const std::vector<BeliefRegistration>& RegisteredBeliefs();
/// nullptr when there is none of that name.
const PlannerRegistration* FindRegisteredPlanner(std::string_view name);
const BeliefRegistration* FindRegisteredBelief(std::string_view name);
/// The names, in order (the choices of the `planner` and `belief` parameters).
std::vector<std::string> RegisteredPlannerNames();
std::vector<std::string> RegisteredBeliefNames();

/// The parameters the recovery loop and the mission read whatever the planner and belief.
const std::vector<std::string>& LoopReads();

/// The NBM3P parameters as the rollouts need them: the look-ahead and impossible-mode rules copied from
/// the execution (one source for the look-ahead and the rule, not two settings to keep equal).
Nbm3pParams Nbm3pParamsOf(const PlannerConfig& config);

}  // namespace m3p
