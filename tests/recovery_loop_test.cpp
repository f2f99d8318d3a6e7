// Algorithm 3's replan trigger (sim/replan_trigger.hpp), rule by rule, as the pure function it is.
#include <gtest/gtest.h>

#include <string>

#include "m3p/sim/replan_trigger.hpp"

namespace m3p {
namespace {

// A policy of 100 steps chosen for 6 hypotheses, 20 steps in, nothing changed.
LoopStepState Steady() {
  LoopStepState s;
  s.next_control = 20;
  s.policy_steps = 100;
  s.modes = 6;
  s.policy_modes = 6;
  s.alive_before = 6;
  s.alive = 6;
  s.step = 120;
  s.last_replan_step = 100;
  return s;
}

const auto kNoCollision = [] { return false; };
const auto kCollision = [] { return true; };

std::string Reason(const LoopStepState& s, const ExecutionParams& ep = {}, int max_planning_modes = 64,
                   bool collision = false) {
  const ReplanTrigger t = collision ? NextReplan(s, ep, max_planning_modes, kCollision)
                                    : NextReplan(s, ep, max_planning_modes, kNoCollision);
  return t.replan ? t.reason : "";
}

TEST(ReplanTrigger, NothingChangedKeepsThePolicy) { EXPECT_EQ(Reason(Steady()), ""); }

TEST(ReplanTrigger, AHypothesisRuledOutReplans) {
  LoopStepState s = Steady();
  s.alive = 5;
  s.modes = 5;
  EXPECT_EQ(Reason(s), "modes_changed");
}

// A particle belief's new cluster is not a hypothesis the policy was chosen for: no replan.
TEST(ReplanTrigger, ANewHypothesisIsNoReasonToReplan) {
  LoopStepState s = Steady();
  s.modes = 7;
  EXPECT_EQ(Reason(s), "");
}

// Above replan_every_change_up_to_modes, only a drop below replan_drop_fraction of the count at the
// last replan replans.
TEST(ReplanTrigger, LargeBeliefsReplanOnADropOnly) {
  ExecutionParams ep;
  ep.replan_every_change_up_to_modes = 16;
  ep.replan_drop_fraction = 0.75;
  LoopStepState s = Steady();
  s.policy_modes = 40;
  s.alive_before = 35;
  s.alive = 31;  // 31 >= 0.75 x 40 = 30
  s.modes = 31;
  EXPECT_EQ(Reason(s, ep), "");
  s.alive = 29;
  s.modes = 29;
  EXPECT_EQ(Reason(s, ep), "modes_changed");
  // ... and every change once few are left.
  s.policy_modes = 20;
  s.alive_before = 16;
  s.alive = 15;
  EXPECT_EQ(Reason(s, ep), "modes_changed");
}

TEST(ReplanTrigger, AUsedUpPolicyReplansAndMarksItsTargetVisitedWhenNothingChanged) {
  LoopStepState s = Steady();
  s.next_control = 100;
  ReplanTrigger t = NextReplan(s, {}, 64, kNoCollision);
  EXPECT_TRUE(t.replan);
  EXPECT_STREQ(t.reason, "policy_done");
  EXPECT_TRUE(t.mark_visited);
  s.policy_modes = 8;  // two left since it was chosen: progress
  t = NextReplan(s, {}, 64, kNoCollision);
  EXPECT_STREQ(t.reason, "policy_done");
  EXPECT_FALSE(t.mark_visited);
}

TEST(ReplanTrigger, TheLookaheadIsCheckedOnlyWhenDue) {
  ExecutionParams ep;
  ep.min_steps_between_lookahead_replans = 10;
  LoopStepState s = Steady();
  s.step = s.last_replan_step + 9;
  bool asked = false;
  ReplanTrigger t = NextReplan(s, ep, 64, [&] { return asked = true; });
  EXPECT_FALSE(t.replan);
  EXPECT_FALSE(asked);
  s.step = s.last_replan_step + 10;
  EXPECT_EQ(Reason(s, ep, 64, /*collision=*/true), "lookahead_collision");
  EXPECT_EQ(Reason(s, ep, 64, /*collision=*/false), "");
}

TEST(ReplanTrigger, ABumpReplansFirstAndMarksTheTargetWhenItToldNothing) {
  LoopStepState s = Steady();
  s.bumped = true;
  ReplanTrigger t = NextReplan(s, {}, 64, kCollision);
  EXPECT_STREQ(t.reason, "bump");
  EXPECT_TRUE(t.mark_visited);
  s.alive = 4;
  t = NextReplan(s, {}, 64, kCollision);
  EXPECT_STREQ(t.reason, "bump");
  EXPECT_FALSE(t.mark_visited);
  s.exploring = true;  // an exploratory motion has no target
  s.alive = 6;
  EXPECT_FALSE(NextReplan(s, {}, 64, kCollision).mark_visited);
}

TEST(ReplanTrigger, AnExploratoryMotionGoesOnThroughChangesOfALargeBelief) {
  LoopStepState s = Steady();
  s.exploring = true;
  s.policy_modes = 900;
  s.alive_before = 800;
  s.alive = 700;
  s.modes = 700;
  EXPECT_EQ(Reason(s, {}, 64), "");
  s.observation_changed = true;
  EXPECT_EQ(Reason(s, {}, 64), "observation_changed");
  s.observation_changed = false;
  s.modes = 60;  // small enough to plan for now
  s.alive = 60;
  EXPECT_EQ(Reason(s, {}, 64), "modes_changed");
  // Chosen for a small belief: any hypothesis ruled out replans.
  s.policy_modes = 10;
  s.alive_before = 10;
  s.alive = 9;
  s.modes = 9;
  EXPECT_EQ(Reason(s, {}, 64), "modes_changed");
  s.next_control = s.policy_steps;
  EXPECT_EQ(Reason(s, {}, 64), "policy_done");
}

}  // namespace
}  // namespace m3p
