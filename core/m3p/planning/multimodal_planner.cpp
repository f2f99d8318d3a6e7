#include "m3p/planning/multimodal_planner.hpp"

#include <algorithm>
#include <chrono>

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
                   const Nbm3pParams& params, CandidatePolicy* out, int variant) {
  const Mode& m = belief[mode];
  const Pose start = m.g.mean;
  const Pose goal = ctx.graph->node(target_node);
  const std::uint64_t key =
      variant == 0 ? StreamKey(ctx.seed, StreamPurpose::kCandidate,
                               {static_cast<std::uint64_t>(ctx.replan_index), static_cast<std::uint64_t>(m.label)})
                   : StreamKey(ctx.seed, StreamPurpose::kCandidate,
                               {static_cast<std::uint64_t>(ctx.replan_index), static_cast<std::uint64_t>(m.label),
                                static_cast<std::uint64_t>(variant)});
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
  const std::size_t per = static_cast<std::size_t>(std::max(1, p_.candidates_per_mode));
  const std::size_t items = belief.size() * per;  // mode-major: mode i's variants are i * per + v
  std::vector<CandidatePolicy> slots(items);
  std::vector<char> ok(items, 0);
  ctx.executor->ForEach(items, 1, [&](std::size_t j) {
    const std::size_t i = j / per;
    if (targets[i] >= 0)
      ok[j] = PlanCandidate(belief, i, targets[i], ctx, p_, &slots[j], static_cast<int>(j % per)) ? 1 : 0;
  });
  std::vector<CandidatePolicy> out;
  for (std::size_t j = 0; j < items; ++j)
    if (ok[j]) out.push_back(std::move(slots[j]));
  return out;
}

PolicyChoice ScorePolicies(const GaussianMixture& belief, std::size_t candidates, std::vector<RolloutResult> rollouts) {
  PolicyChoice c;
  c.modes = static_cast<int>(belief.size());
  if (candidates == 0) return c;
  c.rollouts = std::move(rollouts);
  c.scores.assign(candidates, 0.0);
  for (std::size_t j = 0; j < candidates; ++j) {
    for (std::size_t i = 0; i < belief.size(); ++i)
      c.scores[j] += belief[i].weight * c.rollouts[j * belief.size() + i].gain;
    if (c.best < 0 || c.scores[j] > c.scores[c.best]) c.best = static_cast<int>(j);
  }
  return c;
}

PolicyChoice Nbm3pPlanner::ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                        const PlanningContext& ctx) const {
  if (candidates.empty()) return ScorePolicies(belief, 0, {});
  return ScorePolicies(belief, candidates.size(), RolloutMatrix(belief, candidates, ctx, p_.rollout));
}

PlanResult MultiModalPlanner::PlanAndChoose(const GaussianMixture& belief, const std::vector<int>& targets,
                                            const PlanningContext& ctx) const {
  using Clock = std::chrono::steady_clock;
  PlanResult r;
  const Clock::time_point t0 = Clock::now();
  r.candidates = GenerateCandidates(belief, targets, ctx);
  const Clock::time_point t1 = Clock::now();
  r.choice = ChoosePolicy(belief, r.candidates, ctx);
  const Clock::time_point t2 = Clock::now();
  r.candidates_work_s = std::chrono::duration<double>(t1 - t0).count();
  r.rollouts_work_s = std::chrono::duration<double>(t2 - t1).count();
  r.span_s = r.candidates_work_s + r.rollouts_work_s;
  return r;
}

PlanResult Nbm3pPlanner::PlanAndChoose(const GaussianMixture& belief, const std::vector<int>& targets,
                                       const PlanningContext& ctx) const {
  const RolloutParams& rp = p_.rollout;
  const bool fast = rp.model == "fast";
  if (!fast && rp.model != "exact")
    throw InputError("planner configuration", "rollout.model", "expected exact or fast, got '" + rp.model + "'");
  const std::size_t m = belief.size();
  const std::size_t per = static_cast<std::size_t>(std::max(1, p_.candidates_per_mode));
  const std::size_t items = m * per;  // the order of GenerateCandidates
  std::vector<CandidatePolicy> slots(items);
  std::vector<char> ok(items, 0);
  std::vector<std::vector<RolloutResult>> rollouts(items);
  PipelineTimes times;
  ctx.executor->Pipeline(
      items,
      [&](std::size_t j) -> std::size_t {
        const std::size_t i = j / per;
        if (targets[i] < 0) return 0;
        ok[j] = PlanCandidate(belief, i, targets[i], ctx, p_, &slots[j], static_cast<int>(j % per)) ? 1 : 0;
        if (!ok[j]) return 0;
        rollouts[j].resize(m);
        return fast ? 1 : m;
      },
      [&](std::size_t j, std::size_t t) {
        if (fast)
          RolloutAllHypotheses(belief, slots[j].controls, ctx.models, *ctx.gmm, rp, rollouts[j].data());
        else
          rollouts[j][t] = RolloutPolicy(belief, slots[j].controls, t, ctx.models, *ctx.gmm, rp);
      },
      &times);
  PlanResult r;
  std::vector<RolloutResult> matrix;
  for (std::size_t j = 0; j < items; ++j) {
    if (!ok[j]) continue;
    r.candidates.push_back(std::move(slots[j]));
    matrix.insert(matrix.end(), rollouts[j].begin(), rollouts[j].end());
  }
  r.choice = ScorePolicies(belief, r.candidates.size(), std::move(matrix));
  r.candidates_work_s = times.FirstWork();
  r.rollouts_work_s = times.SecondWork();
  r.span_s = times.Span();
  return r;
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
