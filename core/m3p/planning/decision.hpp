#pragma once
// The planner seam of the receding-horizon loop (Algorithm 3, sim/recovery.hpp): at every decision the
// loop hands a RecoveryPlanner the belief (belief/belief.hpp) and what the loop knows (DecisionState,
// never the truth), and executes the policy of the Decision it returns, or ends the recovery with the
// Decision's verdict. A planner is registered by name with a factory (sim/registry.hpp); it is
// stateless (a decision is a function of its arguments: randomness comes from the context's seed and
// replan index) and may use the context's executor.
//
// NBM3P and the random policy of the paper's Remark 1 share one decision procedure
// (planning/nbm3p_decision.hpp): targets, candidates, rollouts, the fallback to more targets, the
// exploratory motion, the verdicts. Other planners implement Decide as they see fit and fill the parts
// of the record that apply to them.

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "m3p/belief/belief.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/planning/path_processing.hpp"
#include "m3p/planning/policy.hpp"

namespace m3p {

struct ReplanRecord {
  int step = 0;        ///< executed steps before this replan
  std::string reason;  ///< "initial", "modes_changed", "lookahead_collision", "policy_done", "observation_changed"
  /// "nbm3p" (Algorithms 4-6), "exploration" (an exploratory motion, planning/exploration.hpp), or
  /// "none" (nothing admissible: the recovery ends here)
  std::string kind = "nbm3p";
  int modes_before = 0;
  std::vector<int> mode_labels;       ///< labels of the modes alive at this replan
  std::vector<int> targets;           ///< target node per mode (-1: none eligible)
  std::vector<int> candidate_labels;  ///< source mode label of each candidate
  int candidates = 0;
  int chosen = -1;               ///< index into the candidates
  int chosen_source_label = -1;  ///< label of the mode the chosen policy was planned from
  int chosen_steps = 0;          ///< length of the chosen policy
  double best_score = 0.0;
  std::vector<double> scores;
  std::vector<double> risks;        ///< per candidate: weight of the hypotheses whose own robot collides
  double chosen_risk = 0.0;         ///< risk of the chosen policy (or exploratory motion)
  double chosen_information = 0.0;  ///< its expected information (modes, or nats for exploration)
  bool informative = false;         ///< the choice is expected to tell modes apart
  int targets_per_mode = 1;         ///< targets per mode the candidates were planned for
  double targets_s = 0.0;
  /// Compute of the candidate (RRT*, post-processing, controls) and rollout tasks, each summed over
  /// threads: the two phases run as one pipeline (MultiModalPlanner::PlanAndChoose) and overlap.
  double candidates_s = 0.0;
  double rollouts_s = 0.0;
  double pipeline_s = 0.0;  ///< wall time of candidates and rollouts together
  double span_s = 0.0;      ///< their critical path (wall time with unlimited threads)
  double compute_s = 0.0;   ///< wall time of the replan: targets + pipeline
  // Path post-processing and controls, one entry per candidate (in candidate order).
  std::vector<PathRefinementStats> candidate_paths;
  std::vector<std::string> candidate_controls;  ///< "track" or "turn_and_drive"
  int refinements = 0;           ///< candidates whose path an optimiser refined (PathRefinementStats::attempted)
  int refinements_rejected = 0;  ///< ... whose refinement failed the validity check (input path kept)
  int tracking_fallbacks = 0;    ///< candidates whose tracked trajectory failed the check (turn-and-drive used)
  double refine_s = 0.0;         ///< sum of the candidates' refinement times (part of candidates_s)
};

/// What the loop knows at a decision besides the belief (never the truth).
struct DecisionState {
  int step = 0;                   ///< executed steps of this recovery
  bool last_step_bumped = false;  ///< the last step was a bump: the robot is in contact ahead
  int exploration_motions = 0;    ///< exploratory motions chosen so far
  int uninformative_motions = 0;  ///< exploratory motions in a row expected to learn nothing
};

/// How a decision ends.
enum class Verdict {
  kExecute,       ///< execute candidates[choice.best]
  kUnsolvable,    ///< nothing can tell the hypotheses apart (Decision::unsolvable_reason)
  kNoCandidates,  ///< the planner found no policy
};

struct Decision {
  ReplanRecord record;  ///< the planner's part: kind, targets, phase timings, targets per mode (the loop adds the rest)
  std::vector<int> targets;
  std::vector<CandidatePolicy> candidates;
  PolicyChoice choice;
  Verdict verdict = Verdict::kExecute;
  std::string unsolvable_reason;  ///< "indistinguishable", "no_admissible_motion"
  /// The verdict came before any choice was made (the candidates were not worth recording): observers
  /// are not shown this decision.
  bool ended_before_choice = false;
  /// The policy is an exploratory motion: the loop's exploration rules of replanning apply
  /// (planning/exploration.hpp).
  bool exploratory = false;
  /// An exploratory motion chosen although it is not expected to tell modes apart.
  bool uninformative = false;
  /// The labels of the hypotheses whose foreseen collision the choice accepted (its risk), sorted: the
  /// look-ahead lets them be (ExecutionParams::lookahead_skips_accepted_modes).
  std::vector<int> accepted;
  /// Exploration was evaluated: the least collision risk of an informative exploratory motion.
  std::optional<double> required_risk;
};

/// The policy of a planner that executes one open-loop control sequence (a turn-and-drive motion, or a
/// path of them): planned from hypothesis `source_mode` at `start`, its noise-free trajectory.
inline CandidatePolicy MotionPolicy(const UnicycleModel& motion, int source_mode, const Pose& start,
                                    std::vector<Control> controls, double path_length_m) {
  CandidatePolicy c;
  c.source_mode = source_mode;
  c.source_label = -1;
  c.start = start;
  c.controls = std::move(controls);
  c.waypoints = NominalTrajectory(motion, c.start, c.controls);
  c.target = c.waypoints.back();
  c.path_length_m = path_length_m;
  c.controls_kind = "turn_and_drive";
  return c;
}

/// The choice of a decision's only candidate, with what it scored.
inline PolicyChoice SingleChoice(int modes, double score, double information, double risk, bool informative) {
  PolicyChoice c;
  c.modes = modes;
  c.best = 0;
  c.scores = {score};
  c.information = {information};
  c.risk = {risk};
  c.informative = informative;
  return c;
}

class RecoveryPlanner {
 public:
  virtual ~RecoveryPlanner() = default;
  virtual Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const = 0;
};

/// The one exception to "never the truth": a planner that is told the true pose, the witness of the
/// optimal bound (the `oracle` planner, planning/oracle_planner.hpp). It cheats by construction and is
/// an evaluation tool, never a baseline to beat. The loop (sim/recovery.cpp) calls DecideKnowingTruth
/// for it; every other planner gets Decide and never sees the truth.
class TruthInformedPlanner : public RecoveryPlanner {
 public:
  Decision Decide(const Belief& /*belief*/, const PlanningContext& /*ctx*/,
                  const DecisionState& /*state*/) const final {
    throw std::logic_error("a truth-informed planner decides only when told the truth (DecideKnowingTruth)");
  }
  virtual Decision DecideKnowingTruth(const Belief& belief, const PlanningContext& ctx, const DecisionState& state,
                                      const Pose& truth) const = 0;
};

}  // namespace m3p
