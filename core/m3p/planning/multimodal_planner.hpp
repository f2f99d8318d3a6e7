#pragma once
// The two key steps of M3P (Algorithm 3, lines 3-4) behind one interface, phase by phase, so that
// the episode runner can time and observe each phase and planners can be swapped (NBM3P, the
// random-policy baseline):
//   1. SelectTargets       - a target per mode (Algorithm 4 for NBM3P)
//   2. GenerateCandidates  - one open-loop policy per mode (RRT* + post-processing + controls)
//   3. ChoosePolicy        - pick the policy to execute (Algorithm 5 with Algorithm 6 for NBM3P)
// Implementations are stateless: a call's result is a function of its arguments (randomness comes
// from the context's seed and replan index), and they may use the context's executor.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/distinguishing_targets.hpp"
#include "m3p/planning/models.hpp"
#include "m3p/planning/path_processing.hpp"
#include "m3p/planning/path_tracking.hpp"
#include "m3p/planning/policy.hpp"
#include "m3p/planning/rollout.hpp"
#include "m3p/planning/rrt_star.hpp"
#include "m3p/planning/uniqueness_graph.hpp"

namespace m3p {

struct PlanningContext {
  Models models;
  const UniquenessGraph* graph = nullptr;
  const GmmParams* gmm = nullptr;
  const PathPostProcessor* post_processor = nullptr;
  const Executor* executor = nullptr;
  std::uint64_t seed = 0;
  int replan_index = 0;
  /// Targets already reached without any mode leaving, as (mode label, node), sorted; they are not
  /// chosen again for that mode (Nbm3pParams::skip_visited_targets). May be null.
  const std::vector<std::pair<int, int>>* visited_targets = nullptr;
  /// Widens the search when the last choice found nothing informative: candidates for up to this
  /// many targets per mode (0: Nbm3pParams::targets_per_mode).
  int targets_per_mode = 0;
  /// Roll out with the fast model whatever rollout.model says (NBM3P planning for a large belief that
  /// could not explore: ExplorationParams::plan_large_when_stuck). Ignored with the hypothesis collision
  /// model, which only the exact rollouts compute.
  bool fast_rollouts = false;
};

struct PolicyChoice {
  int best = -1;                    ///< index into the candidates, -1 if none
  std::vector<double> scores;       ///< per candidate: what the selection ranked by
  std::vector<double> information;  ///< per candidate: sum_i w_i (information under hypothesis i)
  std::vector<double> risk;         ///< per candidate: weight of the hypotheses whose own robot collides
  /// gain[j * modes + i] = Delta I_ij for candidate j under hypothesis i (empty if not evaluated)
  std::vector<RolloutResult> rollouts;
  int modes = 0;
  /// The chosen candidate is expected to tell modes apart (information > 0) within the risk bound.
  /// False with best >= 0: the paper's rule picked a policy that gains nothing, or no candidate is
  /// informative within the bound (kChanceConstrained then returns best = -1).
  bool informative = false;
};

/// The candidate and rollout phases of one replan, with what they cost.
struct PlanResult {
  std::vector<CandidatePolicy> candidates;
  PolicyChoice choice;
  double candidates_work_s = 0.0;  ///< compute of the candidate tasks (summed over threads)
  double rollouts_work_s = 0.0;    ///< compute of the rollout tasks (summed over threads)
  double span_s = 0.0;             ///< critical path of the two phases (their wall time on unlimited threads)
};

class MultiModalPlanner {
 public:
  virtual ~MultiModalPlanner() = default;
  virtual std::string name() const = 0;
  virtual std::vector<int> SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const = 0;
  virtual std::vector<CandidatePolicy> GenerateCandidates(const GaussianMixture& belief,
                                                          const std::vector<int>& targets,
                                                          const PlanningContext& ctx) const = 0;
  virtual PolicyChoice ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                    const PlanningContext& ctx) const = 0;
  /// GenerateCandidates then ChoosePolicy, as one step (Algorithm 3, lines 3-4 after the targets),
  /// with the same result. This default runs them one after the other (the work of each is its wall
  /// time); NBM3P pipelines them with no barrier between the phases.
  virtual PlanResult PlanAndChoose(const GaussianMixture& belief, const std::vector<int>& targets,
                                   const PlanningContext& ctx) const;
};

/// Where the targets come from.
enum class TargetRule {
  kUniquenessGraph,  ///< Algorithm 4: the node with the lightest edges into the other neighbourhoods
  kDistinguishing,   ///< the node that tells apart the most mode weight (distinguishing_targets.hpp)
};

/// How Algorithm 5 picks the policy.
enum class PolicySelection {
  /// Algorithm 5 (typo fixed): score_j = sum_i w_i Delta I_ij with the collision charge inside
  /// Delta I_ij; the highest score wins (ties: the lowest candidate index).
  kPaper,
  /// Information first, collisions as a constraint: risk_j = sum_i w_i [hypothesis i's own robot
  /// collides under policy j]; among the candidates with risk_j <= max_collision_risk, the most
  /// informative one (ties: lower risk, shorter policy, lower index). None informative: best = -1.
  kChanceConstrained,
};

/// The information a rollout counts (Algorithm 6's n_0 - n_T, or finer).
enum class InformationMeasure {
  kModeCount,             ///< n_0 - n_T (the paper)
  kWeightEntropy,         ///< H(w_0) - H(w_T), the drop of the weights' entropy [nats]
  kModeCountThenEntropy,  ///< n_0 - n_T, ties broken by the entropy drop
};

struct Nbm3pParams {
  TargetSelectionParams targets;
  RrtStarParams rrt;
  RolloutParams rollout;
  bool align_final_heading = true;  ///< turn to the target node's heading at the end of a policy
  /// How a path becomes controls: "turn_and_drive" (ControlsFromPath), "track" (TrackPath, continuous
  /// controls), or "auto": track when the post-processor is "ceres", turn-and-drive otherwise.
  std::string controls = "auto";
  PathTrackingParams tracking;
  TargetRule target_rule = TargetRule::kDistinguishing;
  DistinguishParams distinguish;
  PolicySelection selection = PolicySelection::kChanceConstrained;
  InformationMeasure information = InformationMeasure::kModeCountThenEntropy;
  double max_collision_risk = 0.05;  ///< kChanceConstrained: the largest admissible risk_j
  int targets_per_mode = 1;          ///< candidates per mode: its best targets (next-best of the ranking)
  bool skip_visited_targets = true;  ///< do not send a mode to a target it reached without progress
  /// Candidates are planned for at most this many modes (0: all): the heaviest ones, skipping a mode
  /// within candidate_spacing_m and candidate_spacing_rad of one already chosen (its policy would be
  /// nearly the same). Every mode is still a hypothesis of every rollout.
  int max_candidate_modes = 16;
  double candidate_spacing_m = 0.5;
  double candidate_spacing_rad = 0.35;
  /// RRT* runs per (mode, target), each from its own stream (variant 0 is the paper's single
  /// candidate): more candidates to choose from, and more tasks to keep many threads busy when there
  /// are few modes. Every variant is planned and rolled out whatever the thread count, so results do
  /// not depend on it.
  int candidates_per_mode = 1;
};

/// The fields of Nbm3pParams as parameters (sim/params.cpp mounts them as "nbm3p.*").
const ParamDecls<Nbm3pParams>& Nbm3pParamDecls();

/// The names Nbm3pParams::controls accepts.
inline const std::vector<std::string>& ControlsKindNames() {
  static const std::vector<std::string> names{"auto", "turn_and_drive", "track"};
  return names;
}

/// "track" or "turn_and_drive" for Nbm3pParams::controls and the post-processor in use; throws
/// InputError for an unknown name.
std::string ResolveControlsKind(const std::string& controls, const PathPostProcessor* post_processor);

/// Plans one candidate for mode `mode` towards `target_node`: RRT*, post-processing, controls. With
/// tracking controls the nominal (noise-free) trajectory is checked state by state and motion by
/// motion with the RRT* validity rule; if any check fails the candidate falls back to turn-and-drive
/// controls on the post-processor's coarse path (CandidatePolicy::tracking_fallback).
/// Returns false when RRT* finds no exact solution. Pure; safe to call concurrently. The RRT* stream
/// is (seed, kCandidate, replan, label) for rank 0 variant 0 (the paper's candidate), (seed, kCandidate,
/// replan, label, rank) for a mode's next-best targets (`target_rank` > 0, Nbm3pParams::targets_per_mode)
/// and (seed, kCandidate, replan, label, rank, variant) for the extra RRT* runs of a target
/// (`variant` > 0, Nbm3pParams::candidates_per_mode).
bool PlanCandidate(const GaussianMixture& belief, std::size_t mode, int target_node, const PlanningContext& ctx,
                   const Nbm3pParams& params, CandidatePolicy* out, int target_rank = 0, int variant = 0);

/// One RRT* job of a replan: a source mode, one of its targets (rank 0 = its best) and an RRT* variant.
struct CandidateJob {
  std::size_t mode = 0;
  int target_node = -1;
  int target_rank = 0;
  int variant = 0;
};

/// The jobs of a replan in candidate order: source modes ascending (CandidateSourceModes), each
/// mode's targets best first, each target's variants. `targets_per_mode` is the context's override
/// (PlanningContext::targets_per_mode) or the parameter; more than one ranks the targets again.
std::vector<CandidateJob> CandidateJobs(const GaussianMixture& belief, const std::vector<int>& targets,
                                        const PlanningContext& ctx, const Nbm3pParams& params);

/// The modes candidates are planned from (Nbm3pParams::max_candidate_modes), ascending.
std::vector<std::size_t> CandidateSourceModes(const GaussianMixture& belief, const Nbm3pParams& params);

/// The target nodes of every mode, best first (up to `count`), by the rule of the parameters,
/// skipping the visited targets of the context.
std::vector<std::vector<int>> RankTargets(const GaussianMixture& belief, const PlanningContext& ctx,
                                          const Nbm3pParams& params, int count);

/// The information of one rollout under `measure` (the collision charge is not information).
double RolloutInformation(const RolloutResult& r, InformationMeasure measure);

/// Algorithm 5 over a rollout matrix (rollouts[j * modes + i] for candidate j under hypothesis i),
/// with the selection rule, information measure and risk bound of the parameters (PolicySelection).
/// The one scoring function of NBM3P: ChoosePolicy and PlanAndChoose both end here.
PolicyChoice ScorePolicies(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                           std::vector<RolloutResult> rollouts, const Nbm3pParams& params);

/// The candidate x mode rollout matrix (Algorithm 6 for every pair), in parallel over pairs.
std::vector<RolloutResult> RolloutMatrix(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                         const PlanningContext& ctx, const RolloutParams& params);

/// NBM3P: Algorithms 4, 5 and 6.
class Nbm3pPlanner final : public MultiModalPlanner {
 public:
  /// Refuses rollout settings no model computes (ValidateRolloutParams) at configuration time.
  explicit Nbm3pPlanner(Nbm3pParams params = {}) : p_(std::move(params)) { ValidateRolloutParams(p_.rollout); }
  const Nbm3pParams& params() const { return p_; }
  std::string name() const override { return "nbm3p"; }
  std::vector<int> SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const override;
  std::vector<CandidatePolicy> GenerateCandidates(const GaussianMixture& belief, const std::vector<int>& targets,
                                                  const PlanningContext& ctx) const override;
  /// Algorithm 5 with the selection rule of the parameters (PolicySelection).
  PolicyChoice ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                            const PlanningContext& ctx) const override;
  /// The same candidates and choice as GenerateCandidates + ChoosePolicy, pipelined on the context's
  /// executor (Executor::Pipeline): the rollouts of a candidate start as soon as its RRT* is done
  /// (one task per hypothesis with the exact model, one per candidate with the fast one).
  PlanResult PlanAndChoose(const GaussianMixture& belief, const std::vector<int>& targets,
                           const PlanningContext& ctx) const override;

 private:
  Nbm3pParams p_;
};

/// The random-policy baseline of the paper's Remark 1: NBM3P's targets and candidates, but the policy
/// is drawn uniformly at random (stream (seed, kBaseline, replan)) instead of by information gain.
class RandomPolicyPlanner final : public MultiModalPlanner {
 public:
  explicit RandomPolicyPlanner(Nbm3pParams params = {}) : nbm3p_(std::move(params)) {}
  std::string name() const override { return "random"; }
  std::vector<int> SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const override {
    return nbm3p_.SelectTargets(belief, ctx);
  }
  std::vector<CandidatePolicy> GenerateCandidates(const GaussianMixture& belief, const std::vector<int>& targets,
                                                  const PlanningContext& ctx) const override {
    return nbm3p_.GenerateCandidates(belief, targets, ctx);
  }
  PolicyChoice ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                            const PlanningContext& ctx) const override;

 private:
  Nbm3pPlanner nbm3p_;
};

/// The most-likely-hypothesis heuristic (Nourbakhsh et al. 1995; Cassandra, Kaelbling and Kurien 1996)
/// on NBM3P's machinery: act as if the heaviest mode were the truth and go where it would be told apart
/// from the others: the heaviest mode's best distinguishing target (Nbm3pParams::max_candidate_modes = 1
/// picks it: the first of equally heavy modes), one RRT* policy to it, executed without rollouts. Known
/// to dither when two hypotheses are close in weight: nothing here keeps it from doing so.
class MostLikelyPlanner final : public MultiModalPlanner {
 public:
  explicit MostLikelyPlanner(Nbm3pParams params);
  std::string name() const override { return "mlh"; }
  std::vector<int> SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const override {
    return nbm3p_.SelectTargets(belief, ctx);
  }
  std::vector<CandidatePolicy> GenerateCandidates(const GaussianMixture& belief, const std::vector<int>& targets,
                                                  const PlanningContext& ctx) const override {
    return nbm3p_.GenerateCandidates(belief, targets, ctx);
  }
  /// The heaviest mode's candidate for its best target (the first); nothing is evaluated.
  PolicyChoice ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                            const PlanningContext& ctx) const override;

 private:
  Nbm3pPlanner nbm3p_;
};

}  // namespace m3p
