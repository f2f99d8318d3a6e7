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
};

struct PolicyChoice {
  int best = -1;               ///< index into the candidates, -1 if none
  std::vector<double> scores;  ///< per candidate
  /// gain[j * modes + i] = Delta I_ij for candidate j under hypothesis i (empty if not evaluated)
  std::vector<RolloutResult> rollouts;
  int modes = 0;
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

struct Nbm3pParams {
  TargetSelectionParams targets;
  RrtStarParams rrt;
  RolloutParams rollout;
  bool align_final_heading = true;  ///< turn to the target node's heading at the end of a policy
  /// How a path becomes controls: "turn_and_drive" (ControlsFromPath), "track" (TrackPath, continuous
  /// controls), or "auto": track when the post-processor is "ceres", turn-and-drive otherwise.
  std::string controls = "auto";
  PathTrackingParams tracking;
  /// RRT* runs per mode, each from its own stream (variant 0 is the paper's single candidate): more
  /// candidates to choose from, and more tasks to keep many threads busy when there are few modes.
  /// Every variant is planned and rolled out whatever the thread count, so results do not depend on it.
  int candidates_per_mode = 1;
};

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
/// Returns false when RRT* finds no exact solution. Pure; safe to call concurrently.
/// `variant` > 0 selects another RRT* stream for the same mode (Nbm3pParams::candidates_per_mode).
bool PlanCandidate(const GaussianMixture& belief, std::size_t mode, int target_node, const PlanningContext& ctx,
                   const Nbm3pParams& params, CandidatePolicy* out, int variant = 0);

/// Algorithm 5 (typo fixed) over a rollout matrix (rollouts[j * modes + i] for candidate j under
/// hypothesis i): score_j = sum_i w_i Delta I_ij, the highest score wins (ties: the lowest index).
PolicyChoice ScorePolicies(const GaussianMixture& belief, std::size_t candidates, std::vector<RolloutResult> rollouts);

/// The candidate x mode rollout matrix (Algorithm 6 for every pair), in parallel over pairs.
std::vector<RolloutResult> RolloutMatrix(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                         const PlanningContext& ctx, const RolloutParams& params);

/// NBM3P: Algorithms 4, 5 and 6.
class Nbm3pPlanner final : public MultiModalPlanner {
 public:
  explicit Nbm3pPlanner(Nbm3pParams params = {}) : p_(std::move(params)) {}
  const Nbm3pParams& params() const { return p_; }
  std::string name() const override { return "nbm3p"; }
  std::vector<int> SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const override;
  std::vector<CandidatePolicy> GenerateCandidates(const GaussianMixture& belief, const std::vector<int>& targets,
                                                  const PlanningContext& ctx) const override;
  /// Algorithm 5 (typo fixed): score_j = sum_i w_i Delta I_ij; the highest score wins (ties: the
  /// lowest candidate index).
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

}  // namespace m3p
