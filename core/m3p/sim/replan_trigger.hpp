#pragma once
// Algorithm 3, line 7: when the receding-horizon loop replans, as a pure function of the loop's state
// after an executed step (sim/recovery.cpp calls it; tests/recovery_loop_test.cpp checks every rule).
//
//   - A bump: the policy in hand drives on into the obstacle; choose again from the contact. A bump that
//     told no hypothesis apart marks the policy's target visited for its hypothesis (as a target reached
//     without progress), or NBM3P would plan the same bump again.
//   - An exploratory motion (planning/exploration.hpp) goes on through changes of a large belief
//     (samples leave at almost every step) and is chosen again when it is used up, when what the robot
//     sees changes, when the belief becomes small enough to plan for, or, once it is, when one of the
//     hypotheses it was chosen for is ruled out.
//   - Otherwise: one of the hypotheses the policy was chosen for ruled out by the step (Algorithm 3's
//     change in the number of modes; a mixture only ever loses modes, a particle belief may also gain
//     clusters, which is no reason to abandon the policy in hand) (for a belief of more than
//     replan_every_change_up_to_modes, only once it has fallen below replan_drop_fraction x the count
//     at the last replan); the policy used up (its target reached: visited, when nothing changed since
//     the policy was chosen); a foreseen collision of a hypothesis within lookahead_steps, checked at most
//     every min_steps_between_lookahead_replans steps.

#include <cstddef>
#include <functional>

#include "m3p/sim/planner_config.hpp"

namespace m3p {

struct LoopStepState {
  bool bumped = false;               ///< this step was a bump
  bool exploring = false;            ///< the policy in hand is an exploratory motion
  std::size_t next_control = 0;      ///< index of the policy's next control
  std::size_t policy_steps = 0;      ///< the policy's length
  std::size_t modes = 0;             ///< hypotheses after this step
  int policy_modes = 0;              ///< hypotheses when the policy was chosen
  /// Of the hypotheses the policy was chosen for, how many are alive before and after this step (a
  /// mixture never gains a hypothesis, so for it these are the hypothesis counts; a particle belief's
  /// new clusters are not what the policy was chosen for).
  std::size_t alive_before = 0;
  std::size_t alive = 0;
  int step = 0;                      ///< executed steps of the recovery
  int last_replan_step = 0;          ///< executed steps at the last decision
  bool observation_changed = false;  ///< exploring: the IDs seen differ from those when it was chosen
};

struct ReplanTrigger {
  bool replan = false;
  const char* reason = "";    ///< "bump", "policy_done", "observation_changed", "modes_changed", "lookahead_collision"
  bool mark_visited = false;  ///< the policy's (hypothesis, target) was reached or bumped without progress
};

/// `lookahead_collision` is evaluated only when the look-ahead is due and nothing else triggered.
ReplanTrigger NextReplan(const LoopStepState& s, const ExecutionParams& execution, int max_planning_modes,
                         const std::function<bool()>& lookahead_collision);

}  // namespace m3p
