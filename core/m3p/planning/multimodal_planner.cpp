#include "m3p/planning/multimodal_planner.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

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

// Index of the first job of the same mode as job k (jobs are grouped by mode).
std::size_t FirstJobOfMode(const std::vector<std::pair<std::size_t, int>>& jobs, std::size_t k) {
  std::size_t f = k;
  while (f > 0 && jobs[f - 1].first == jobs[k].first) --f;
  return f;
}

}  // namespace

bool PlanCandidate(const GaussianMixture& belief, std::size_t mode, int target_node, const PlanningContext& ctx,
                   const Nbm3pParams& params, CandidatePolicy* out, int target_rank) {
  const Mode& m = belief[mode];
  const Pose start = m.g.mean;
  const Pose goal = ctx.graph->node(target_node);
  const std::uint64_t replan = static_cast<std::uint64_t>(ctx.replan_index);
  const std::uint64_t label = static_cast<std::uint64_t>(m.label);
  const std::uint64_t key = target_rank == 0 ? StreamKey(ctx.seed, StreamPurpose::kCandidate, {replan, label})
                                             : StreamKey(ctx.seed, StreamPurpose::kCandidate,
                                                         {replan, label, static_cast<std::uint64_t>(target_rank)});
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
  ctx.executor->ForEach(out.size(), 1, [&](std::size_t k) {
    const std::size_t j = k / m, i = k % m;
    out[k] = RolloutPolicy(belief, candidates[j].controls, i, ctx.models, *ctx.gmm, params);
  });
  return out;
}

std::vector<std::size_t> CandidateSourceModes(const GaussianMixture& belief, const Nbm3pParams& params) {
  const std::size_t m = belief.size();
  std::vector<std::size_t> all(m);
  std::iota(all.begin(), all.end(), 0);
  if (params.max_candidate_modes <= 0 || m <= static_cast<std::size_t>(params.max_candidate_modes)) return all;
  std::vector<std::size_t> by_weight = all;
  std::stable_sort(by_weight.begin(), by_weight.end(),
                   [&](std::size_t a, std::size_t b) { return belief[a].weight > belief[b].weight; });
  std::vector<std::size_t> chosen;
  const double d2 = params.candidate_spacing_m * params.candidate_spacing_m;
  for (std::size_t i : by_weight) {
    if (static_cast<int>(chosen.size()) >= params.max_candidate_modes) break;
    bool near = false;
    for (std::size_t c : chosen) {
      const Pose& a = belief[i].g.mean;
      const Pose& b = belief[c].g.mean;
      near = (Position(a) - Position(b)).squaredNorm() < d2 &&
             std::abs(WrapAngle(a[2] - b[2])) < params.candidate_spacing_rad;
      if (near) break;
    }
    if (!near) chosen.push_back(i);
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

std::vector<std::vector<int>> RankTargets(const GaussianMixture& belief, const PlanningContext& ctx,
                                          const Nbm3pParams& params, int count) {
  std::vector<std::vector<int>> excluded;
  if (params.skip_visited_targets && ctx.visited_targets && !ctx.visited_targets->empty()) {
    excluded.resize(belief.size());
    for (std::size_t i = 0; i < belief.size(); ++i) {
      for (const auto& [label, node] : *ctx.visited_targets)
        if (label == belief[i].label) excluded[i].push_back(node);
      std::sort(excluded[i].begin(), excluded[i].end());
    }
  }
  const std::vector<std::vector<int>>* skip = excluded.empty() ? nullptr : &excluded;
  if (params.target_rule == TargetRule::kUniquenessGraph) {
    std::vector<Pose> means;
    means.reserve(belief.size());
    for (const Mode& m : belief.modes()) means.push_back(m.g.mean);
    return RankTargetNodes(means, *ctx.graph, params.targets, count, skip);
  }
  std::vector<std::vector<int>> ranked =
      RankDistinguishingTargets(belief, *ctx.graph, ctx.models, params.targets, params.distinguish, count, skip);
  // A mode for which no node in reach distinguishes anything keeps Algorithm 4's targets: the rollouts
  // judge them.
  bool any_empty = false;
  for (const auto& r : ranked) any_empty |= r.empty();
  if (any_empty) {
    std::vector<Pose> means;
    for (const Mode& m : belief.modes()) means.push_back(m.g.mean);
    const std::vector<std::vector<int>> paper = RankTargetNodes(means, *ctx.graph, params.targets, count, skip);
    for (std::size_t i = 0; i < ranked.size(); ++i)
      if (ranked[i].empty()) ranked[i] = paper[i];
  }
  return ranked;
}

double RolloutInformation(const RolloutResult& r, InformationMeasure measure) {
  const double modes = static_cast<double>(r.modes_before - r.modes_after);
  if (measure == InformationMeasure::kWeightEntropy) return r.entropy_before - r.entropy_after;
  return modes;
}

std::vector<int> Nbm3pPlanner::SelectTargets(const GaussianMixture& belief, const PlanningContext& ctx) const {
  const std::vector<std::vector<int>> ranked = RankTargets(belief, ctx, p_, 1);
  std::vector<int> targets(belief.size(), -1);
  for (std::size_t i = 0; i < ranked.size(); ++i)
    if (!ranked[i].empty()) targets[i] = ranked[i][0];
  return targets;
}

std::vector<CandidatePolicy> Nbm3pPlanner::GenerateCandidates(const GaussianMixture& belief,
                                                              const std::vector<int>& targets,
                                                              const PlanningContext& ctx) const {
  const std::vector<std::size_t> sources = CandidateSourceModes(belief, p_);
  const int per_mode = std::max(1, ctx.targets_per_mode > 0 ? ctx.targets_per_mode : p_.targets_per_mode);
  // (mode, target) pairs in mode order, each mode's targets best first.
  std::vector<std::pair<std::size_t, int>> jobs;
  if (per_mode == 1) {
    for (std::size_t i : sources)
      if (targets[i] >= 0) jobs.emplace_back(i, targets[i]);
  } else {
    const std::vector<std::vector<int>> ranked = RankTargets(belief, ctx, p_, per_mode);
    for (std::size_t i : sources)
      for (int t : ranked[i]) jobs.emplace_back(i, t);
  }
  std::vector<CandidatePolicy> slots(jobs.size());
  std::vector<char> ok(jobs.size(), 0);
  ctx.executor->ForEach(jobs.size(), 1, [&](std::size_t k) {
    // A mode's second and later targets get RRT* streams of their own (rank > 0 in the key).
    const int rank = static_cast<int>(k - FirstJobOfMode(jobs, k));
    ok[k] = PlanCandidate(belief, jobs[k].first, jobs[k].second, ctx, p_, &slots[k], rank) ? 1 : 0;
  });
  std::vector<CandidatePolicy> out;
  for (std::size_t k = 0; k < jobs.size(); ++k)
    if (ok[k]) out.push_back(std::move(slots[k]));
  return out;
}

PolicyChoice Nbm3pPlanner::ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                        const PlanningContext& ctx) const {
  PolicyChoice c;
  const std::size_t m = belief.size();
  c.modes = static_cast<int>(m);
  if (candidates.empty()) return c;
  c.rollouts = RolloutMatrix(belief, candidates, ctx, p_.rollout);
  const std::size_t nc = candidates.size();
  c.scores.assign(nc, 0.0);
  c.information.assign(nc, 0.0);
  c.risk.assign(nc, 0.0);
  std::vector<double> entropy(nc, 0.0);
  for (std::size_t j = 0; j < nc; ++j) {
    for (std::size_t i = 0; i < m; ++i) {
      const RolloutResult& r = c.rollouts[j * m + i];
      const double w = belief[i].weight;
      c.information[j] += w * RolloutInformation(r, p_.information);
      entropy[j] += w * (r.entropy_before - r.entropy_after);
      if (r.risk_collision) c.risk[j] += w;
      if (p_.selection == PolicySelection::kPaper) c.scores[j] += w * r.gain;
    }
  }
  constexpr double kTie = 1e-9;
  if (p_.selection == PolicySelection::kPaper) {
    for (std::size_t j = 0; j < nc; ++j)
      if (c.best < 0 || c.scores[j] > c.scores[c.best]) c.best = static_cast<int>(j);
    c.informative = c.information[c.best] > kTie;
    return c;
  }
  const bool lexicographic = p_.information == InformationMeasure::kModeCountThenEntropy;
  auto better = [&](std::size_t a, std::size_t b) {  // is candidate a preferred to candidate b?
    if (std::abs(c.information[a] - c.information[b]) > kTie) return c.information[a] > c.information[b];
    if (lexicographic && std::abs(entropy[a] - entropy[b]) > kTie) return entropy[a] > entropy[b];
    if (std::abs(c.risk[a] - c.risk[b]) > kTie) return c.risk[a] < c.risk[b];
    if (candidates[a].controls.size() != candidates[b].controls.size())
      return candidates[a].controls.size() < candidates[b].controls.size();
    return a < b;
  };
  for (std::size_t j = 0; j < nc; ++j) {
    c.scores[j] = c.information[j] + (lexicographic ? 1e-3 * entropy[j] : 0.0);
    if (c.risk[j] > p_.max_collision_risk + kTie) continue;
    const bool informative = c.information[j] > kTie || (lexicographic && entropy[j] > kTie);
    if (!informative) continue;
    if (c.best < 0 || better(j, static_cast<std::size_t>(c.best))) c.best = static_cast<int>(j);
  }
  c.informative = c.best >= 0;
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
  c.informative = true;  // Remark 1: any candidate will do; nothing is evaluated
  return c;
}

}  // namespace m3p
