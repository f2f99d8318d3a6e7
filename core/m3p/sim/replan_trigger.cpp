#include "m3p/sim/replan_trigger.hpp"

namespace m3p {

ReplanTrigger NextReplan(const LoopStepState& s, const ExecutionParams& ep, int max_planning_modes,
                         const std::function<bool()>& lookahead_collision) {
  if (s.bumped) return {true, "bump", !s.exploring && s.alive == s.alive_before};
  const bool used_up = s.next_control >= s.policy_steps;
  const int modes = static_cast<int>(s.modes);
  if (s.exploring) {
    if (used_up) return {true, "policy_done", false};
    if (s.observation_changed) return {true, "observation_changed", false};
    if (modes <= max_planning_modes && s.policy_modes > max_planning_modes) return {true, "modes_changed", false};
    if (s.policy_modes <= max_planning_modes && s.alive < s.alive_before) return {true, "modes_changed", false};
    return {};
  }
  const bool few = static_cast<int>(s.alive) <= ep.replan_every_change_up_to_modes;
  if (s.alive < s.alive_before && (few || static_cast<double>(s.alive) < ep.replan_drop_fraction * s.policy_modes))
    return {true, "modes_changed", false};
  if (used_up) return {true, "policy_done", static_cast<int>(s.alive) == s.policy_modes};
  if (s.step - s.last_replan_step >= ep.min_steps_between_lookahead_replans && lookahead_collision())
    return {true, "lookahead_collision", false};
  return {};
}

}  // namespace m3p
