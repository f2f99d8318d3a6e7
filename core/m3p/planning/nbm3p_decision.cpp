#include "m3p/planning/nbm3p_decision.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <chrono>

#include "m3p/common/format.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

Decision CandidatePolicyPlanner::Decide(const Belief& beliefs, const PlanningContext& base,
                                        const DecisionState& state) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const ExplorationParams& xp = p_.exploration;
  PlanningContext ctx = base;
  Decision d;
  ReplanRecord& r = d.record;
  std::vector<CandidatePolicy>& candidates = d.candidates;
  PolicyChoice& choice = d.choice;
  // Algorithm 4's targets, one per mode.
  auto select_targets = [&] {
    const Clock::time_point t0 = Clock::now();
    ctx.targets_per_mode = 0;
    trace::Span span("nbm3p.targets");
    d.targets = planner_->SelectTargets(belief, ctx);
    r.targets_s += Seconds(t0, Clock::now());
  };
  // Candidates and rollouts as one pipelined step (no barrier between them); the record keeps each
  // phase's work (summed over threads), the pipeline's wall time and its critical path.
  auto plan = [&] {
    const Clock::time_point p0 = Clock::now();
    trace::Span span("nbm3p.candidates_and_rollouts");
    span.Arg("targets", static_cast<long long>(d.targets.size()));
    PlanResult planned = planner_->PlanAndChoose(belief, d.targets, ctx);
    r.pipeline_s += Seconds(p0, Clock::now());
    r.candidates_s += planned.candidates_work_s;
    r.rollouts_s += planned.rollouts_work_s;
    r.span_s += planned.span_s;
    candidates = std::move(planned.candidates);
    choice = std::move(planned.choice);
  };
  bool explore = static_cast<int>(belief.size()) > xp.max_planning_modes;
  if (!explore) {
    select_targets();
    plan();
    r.targets_per_mode = std::max(1, p_.targets_per_mode);
    // Nothing informative within the risk bound: the next-best targets, once.
    if (!choice.informative && !p_.final_choice && p_.fallback_targets_per_mode > r.targets_per_mode) {
      ctx.targets_per_mode = p_.fallback_targets_per_mode;
      plan();
      r.targets_per_mode = p_.fallback_targets_per_mode;
    }
    explore = !choice.informative && !p_.final_choice;
    // (With a bumper the walls may tell twins apart that no view does: exploration first, below.)
    if (explore && !p_.bump_sensing && NoModeCanBeSingledOut(belief, *ctx.graph, ctx.models, p_.distinguish)) {
      r.kind = "none";
      d.targets.clear();
      d.candidates.clear();
      d.choice = PolicyChoice{};
      d.verdict = Verdict::kUnsolvable;
      d.unsolvable_reason = "indistinguishable";
      d.ended_before_choice = true;
      return d;
    }
  }
  if (explore) {
    // Information first: an exploratory motion chosen on the belief itself.
    const Clock::time_point t1 = Clock::now();
    ExplorationParams here = xp;
    here.blocked_ahead = state.last_step_bumped;
    trace::Span span("exploration.choose");
    const ExplorationChoice xc = ChooseExplorationMotion(belief, ctx.models, here, p_.measurement, *ctx.executor);
    r.rollouts_s += Seconds(t1, Clock::now());
    r.kind = "exploration";
    candidates.clear();
    choice = PolicyChoice{};
    choice.modes = static_cast<int>(belief.size());
    d.required_risk = xc.min_informative_risk;
    const bool within = xc.best >= 0 && state.exploration_motions < xp.max_motions;
    const bool usable = within && xc.motions[xc.best].information > 0.0;
    // A large belief may also move without information (the next choice sees new places), a few times
    // in a row; a small one that NBM3P could not help has nothing left to try. With a bumper any belief
    // may: a drive that tells nothing about views may still bump somewhere.
    const bool large = static_cast<int>(belief.size()) > xp.max_planning_modes || p_.bump_sensing;
    if (usable || (large && within && state.uninformative_motions < xp.max_uninformative_motions)) {
      d.uninformative = !usable;
      const ExplorationMotion& mo = xc.motions[xc.best];
      CandidatePolicy c;
      c.source_mode = static_cast<int>(belief.MostLikely());
      c.source_label = -1;
      c.start = belief[c.source_mode].g.mean;
      c.controls = mo.controls;
      c.waypoints = NominalTrajectory(*ctx.models.motion, c.start, c.controls);
      c.target = c.waypoints.back();
      c.path_length_m = mo.drive_m;
      candidates.push_back(std::move(c));
      choice.best = 0;
      choice.scores = {mo.information};
      choice.information = {mo.information};
      choice.risk = {mo.risk};
      choice.informative = mo.information > 0.0;
    }
  }
  // A large belief that cannot explore (no primitive within the risk bound): NBM3P plans for it after
  // all, with the fast rollouts (ExplorationParams::plan_large_when_stuck).
  if (explore && choice.best < 0 && xp.plan_large_when_stuck && static_cast<int>(belief.size()) > xp.max_planning_modes &&
      static_cast<int>(belief.size()) <= xp.plan_large_max_modes && !p_.final_choice) {
    ctx.fast_rollouts = true;
    select_targets();
    plan();
    r.targets_per_mode = std::max(1, p_.targets_per_mode);
    if (choice.informative) {
      explore = false;
      r.kind = "nbm3p";
    } else {  // as exploration left them
      d.targets.clear();
      candidates.clear();
      choice = PolicyChoice{};
      choice.modes = static_cast<int>(belief.size());
    }
  }
  d.exploratory = explore;
  if (choice.best < 0) {
    if (explore) {
      r.kind = "none";
      const bool twins = p_.bump_sensing && static_cast<int>(belief.size()) <= xp.max_planning_modes &&
                         NoModeCanBeSingledOut(belief, *ctx.graph, ctx.models, p_.distinguish);
      d.verdict = Verdict::kUnsolvable;
      d.unsolvable_reason = twins ? "indistinguishable" : "no_admissible_motion";
    } else {
      d.verdict = Verdict::kNoCandidates;
    }
    return d;
  }
  // The hypotheses whose collision this choice accepted (its risk): the look-ahead lets them be.
  if (!explore && !choice.rollouts.empty()) {
    const std::size_t m = belief.size();
    for (std::size_t i = 0; i < m; ++i)
      if (choice.rollouts[choice.best * m + i].risk_collision) d.accepted.push_back(belief[i].label);
    std::sort(d.accepted.begin(), d.accepted.end());
  }
  return d;
}

}  // namespace m3p
