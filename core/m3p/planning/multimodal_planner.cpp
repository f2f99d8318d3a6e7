#include "m3p/planning/multimodal_planner.hpp"

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

std::string ResolveControlsKind(const std::string& controls, const PathPostProcessor* post_processor) {
  if (controls == "track" || controls == "turn_and_drive") return controls;
  if (controls == "auto")
    return post_processor != nullptr && post_processor->name() == "ceres" ? "track" : "turn_and_drive";
  throw InputError("planner configuration", "controls",
                   "expected auto, turn_and_drive or track, got '" + controls + "'");
}

namespace {

// Is the noise-free trajectory of `controls` valid under the RRT* rule (every state, every motion)?
bool NominalTrajectoryValid(const UnicycleModel& model, const Pose& start, const std::vector<Control>& controls,
                            const PlanValidity& validity) {
  Pose x = start;
  if (!validity.StateValid(Position(x))) return false;
  for (const Control& u : controls) {
    const Pose next = model.Propagate(x, u);
    if (!validity.StateValid(Position(next)) || !validity.MotionValid(Position(x), Position(next))) return false;
    x = next;
  }
  return true;
}

}  // namespace

bool PlanCandidate(const GaussianMixture& belief, std::size_t mode, int target_node, const PlanningContext& ctx,
                   const Nbm3pParams& params, CandidatePolicy* out) {
  const Mode& m = belief[mode];
  const Pose start = m.g.mean;
  const Pose goal = ctx.graph->node(target_node);
  const std::uint64_t key =
      StreamKey(ctx.seed, StreamPurpose::kCandidate,
                {static_cast<std::uint64_t>(ctx.replan_index), static_cast<std::uint64_t>(m.label)});
  const PlannedPath path = PlanRrtStar(*ctx.models.map, ctx.models.robot_radius_m, start, goal, params.rrt, key);
  if (!path.solved) return false;
  const PlanValidity validity = MakePlanValidity(*ctx.models.map, ctx.models.robot_radius_m, start, params.rrt);
  ProcessedPath processed;
  if (ctx.post_processor) {
    processed = ctx.post_processor->Process(path.waypoints, validity);
  } else {
    processed.waypoints = processed.coarse_waypoints = path.waypoints;
  }
  out->source_mode = static_cast<int>(mode);
  out->source_label = m.label;
  out->target_node = target_node;
  out->start = start;
  out->target = goal;
  out->refinement = processed.stats;
  out->tracking_fallback = false;
  const UnicycleModel& model = *ctx.models.motion;
  out->controls_kind = ResolveControlsKind(params.controls, ctx.post_processor);
  if (out->controls_kind == "track") {
    TrackedControls tracked = TrackPath(start, processed.waypoints, model, params.tracking, params.align_final_heading);
    if (tracked.ok && NominalTrajectoryValid(model, start, tracked.controls, validity)) {
      out->controls = std::move(tracked.controls);
      out->waypoints = std::move(processed.waypoints);
    } else {
      out->tracking_fallback = true;
      out->controls_kind = "turn_and_drive";
      out->waypoints = std::move(processed.coarse_waypoints);
    }
  } else {
    out->waypoints = std::move(processed.waypoints);
  }
  if (out->controls_kind == "turn_and_drive")
    out->controls = ControlsFromPath(start, out->waypoints, model.params(), params.align_final_heading);
  out->path_length_m = PathLength(out->waypoints);
  return !out->controls.empty();
}

std::vector<RolloutResult> RolloutMatrix(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                         const PlanningContext& ctx, const RolloutParams& params) {
  const std::size_t m = belief.size();
  std::vector<RolloutResult> out(candidates.size() * m);
  if (params.model == "fast") {
    // One task per policy: the fast model evaluates every hypothesis of a policy at once.
    ctx.executor->ForEach(candidates.size(), 1, [&](std::size_t j) {
      RolloutAllHypotheses(belief, candidates[j].controls, ctx.models, *ctx.gmm, params, out.data() + j * m);
    });
    return out;
  }
  if (params.model != "exact")
    throw InputError("planner configuration", "rollout.model", "expected exact or fast, got '" + params.model + "'");
  ctx.executor->ForEach(out.size(), 1, [&](std::size_t k) {
    const std::size_t j = k / m, i = k % m;
    out[k] = RolloutPolicy(belief, candidates[j].controls, i, ctx.models, *ctx.gmm, params);
  });
  return out;
}

std::vector<int> Nbm3pPlanner::SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const {
  std::vector<Pose> means;
  means.reserve(belief.size());
  for (const Mode& m : belief.modes()) means.push_back(m.g.mean);
  return SelectTargetNodes(means, *ctx.graph, p_.targets);
}

std::vector<CandidatePolicy> Nbm3pPlanner::GenerateCandidates(const GaussianMixture& belief,
                                                              const std::vector<int>& targets,
                                                              const PlanningContext& ctx) const {
  const std::size_t m = belief.size();
  std::vector<CandidatePolicy> slots(m);
  std::vector<char> ok(m, 0);
  ctx.executor->ForEach(m, 1, [&](std::size_t i) {
    if (targets[i] >= 0) ok[i] = PlanCandidate(belief, i, targets[i], ctx, p_, &slots[i]) ? 1 : 0;
  });
  std::vector<CandidatePolicy> out;
  for (std::size_t i = 0; i < m; ++i)
    if (ok[i]) out.push_back(std::move(slots[i]));
  return out;
}

PolicyChoice Nbm3pPlanner::ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                        const PlanningContext& ctx) const {
  PolicyChoice c;
  c.modes = static_cast<int>(belief.size());
  if (candidates.empty()) return c;
  c.rollouts = RolloutMatrix(belief, candidates, ctx, p_.rollout);
  c.scores.assign(candidates.size(), 0.0);
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    for (std::size_t i = 0; i < belief.size(); ++i)
      c.scores[j] += belief[i].weight * c.rollouts[j * belief.size() + i].gain;
    if (c.best < 0 || c.scores[j] > c.scores[c.best]) c.best = static_cast<int>(j);
  }
  return c;
}

PolicyChoice RandomPolicyPlanner::ChoosePolicy(const GaussianMixture& belief,
                                               const std::vector<CandidatePolicy>& candidates,
                                               const PlanningContext& ctx) const {
  PolicyChoice c;
  c.modes = static_cast<int>(belief.size());
  if (candidates.empty()) return c;
  Rng rng(ctx.seed, StreamPurpose::kBaseline, {static_cast<std::uint64_t>(ctx.replan_index)});
  c.best = static_cast<int>(rng.UniformInt(candidates.size()));
  c.scores.assign(candidates.size(), 0.0);
  return c;
}

}  // namespace m3p
