#include "m3p/planning/multimodal_planner.hpp"

#include <algorithm>
#include <chrono>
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

}  // namespace

bool PlanCandidate(const GaussianMixture& belief, std::size_t mode, int target_node, const PlanningContext& ctx,
                   const Nbm3pParams& params, CandidatePolicy* out, int target_rank, int variant) {
  const Mode& m = belief[mode];
  const Pose start = m.g.mean;
  const Pose goal = ctx.graph->node(target_node);
  const std::uint64_t replan = static_cast<std::uint64_t>(ctx.replan_index);
  const std::uint64_t label = static_cast<std::uint64_t>(m.label);
  const std::uint64_t rank = static_cast<std::uint64_t>(target_rank);
  // Rank 0 variant 0 keeps the paper's key, rank r the key of main's next-best targets; a variant adds
  // a component of its own (four, so it never meets a rank's three-component key).
  const std::uint64_t key = variant > 0 ? StreamKey(ctx.seed, StreamPurpose::kCandidate,
                                                    {replan, label, rank, static_cast<std::uint64_t>(variant)})
                            : rank == 0 ? StreamKey(ctx.seed, StreamPurpose::kCandidate, {replan, label})
                                        : StreamKey(ctx.seed, StreamPurpose::kCandidate, {replan, label, rank});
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
  ValidateRolloutParams(params);
  if (params.model == "fast") {
    // One task per policy: the fast model evaluates every hypothesis of a policy at once.
    ctx.executor->ForEach(candidates.size(), 1, [&](std::size_t j) {
      RolloutAllHypotheses(belief, candidates[j].controls, ctx.models, *ctx.gmm, params, out.data() + j * m);
    });
    return out;
  }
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
      RankDistinguishingTargets(belief, *ctx.graph, ctx.models, params.targets, params.distinguish, count, skip,
                                ctx.executor ? *ctx.executor : Serial());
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

std::vector<CandidateJob> CandidateJobs(const GaussianMixture& belief, const std::vector<int>& targets,
                                        const PlanningContext& ctx, const Nbm3pParams& params) {
  const std::vector<std::size_t> sources = CandidateSourceModes(belief, params);
  const int per_mode = std::max(1, ctx.targets_per_mode > 0 ? ctx.targets_per_mode : params.targets_per_mode);
  const int variants = std::max(1, params.candidates_per_mode);
  std::vector<CandidateJob> jobs;
  auto add = [&](std::size_t mode, int node, int rank) {
    for (int v = 0; v < variants; ++v) jobs.push_back({mode, node, rank, v});
  };
  if (per_mode == 1) {
    for (std::size_t i : sources)
      if (targets[i] >= 0) add(i, targets[i], 0);
  } else {
    // A mode's second and later targets get RRT* streams of their own (rank > 0 in the key).
    const std::vector<std::vector<int>> ranked = RankTargets(belief, ctx, params, per_mode);
    for (std::size_t i : sources)
      for (std::size_t r = 0; r < ranked[i].size(); ++r) add(i, ranked[i][r], static_cast<int>(r));
  }
  return jobs;
}

std::vector<CandidatePolicy> Nbm3pPlanner::GenerateCandidates(const GaussianMixture& belief,
                                                              const std::vector<int>& targets,
                                                              const PlanningContext& ctx) const {
  const std::vector<CandidateJob> jobs = CandidateJobs(belief, targets, ctx, p_);
  std::vector<CandidatePolicy> slots(jobs.size());
  std::vector<char> ok(jobs.size(), 0);
  ctx.executor->ForEach(jobs.size(), 1, [&](std::size_t k) {
    const CandidateJob& job = jobs[k];
    ok[k] = PlanCandidate(belief, job.mode, job.target_node, ctx, p_, &slots[k], job.target_rank, job.variant) ? 1 : 0;
  });
  std::vector<CandidatePolicy> out;
  for (std::size_t k = 0; k < jobs.size(); ++k)
    if (ok[k]) out.push_back(std::move(slots[k]));
  return out;
}

PolicyChoice ScorePolicies(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                           std::vector<RolloutResult> rollouts, const Nbm3pParams& params) {
  PolicyChoice c;
  const std::size_t m = belief.size();
  c.modes = static_cast<int>(m);
  if (candidates.empty()) return c;
  M3P_CHECK(rollouts.size() == candidates.size() * m, "ScorePolicies: the rollout matrix is candidates x modes");
  c.rollouts = std::move(rollouts);
  const std::size_t nc = candidates.size();
  c.scores.assign(nc, 0.0);
  c.information.assign(nc, 0.0);
  c.risk.assign(nc, 0.0);
  std::vector<double> entropy(nc, 0.0);
  for (std::size_t j = 0; j < nc; ++j) {
    for (std::size_t i = 0; i < m; ++i) {
      const RolloutResult& r = c.rollouts[j * m + i];
      const double w = belief[i].weight;
      c.information[j] += w * RolloutInformation(r, params.information);
      entropy[j] += w * (r.entropy_before - r.entropy_after);
      if (r.risk_collision) c.risk[j] += w;
      if (params.selection == PolicySelection::kPaper) c.scores[j] += w * r.gain;
    }
  }
  constexpr double kTie = 1e-9;
  if (params.selection == PolicySelection::kPaper) {
    for (std::size_t j = 0; j < nc; ++j)
      if (c.best < 0 || c.scores[j] > c.scores[c.best]) c.best = static_cast<int>(j);
    c.informative = c.information[c.best] > kTie;
    return c;
  }
  const bool lexicographic = params.information == InformationMeasure::kModeCountThenEntropy;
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
    if (c.risk[j] > params.max_collision_risk + kTie) continue;
    const bool informative = c.information[j] > kTie || (lexicographic && entropy[j] > kTie);
    if (!informative) continue;
    if (c.best < 0 || better(j, static_cast<std::size_t>(c.best))) c.best = static_cast<int>(j);
  }
  c.informative = c.best >= 0;
  return c;
}

PolicyChoice Nbm3pPlanner::ChoosePolicy(const GaussianMixture& belief, const std::vector<CandidatePolicy>& candidates,
                                        const PlanningContext& ctx) const {
  if (candidates.empty()) return ScorePolicies(belief, candidates, {}, p_);
  RolloutParams rp = p_.rollout;
  if (ctx.fast_rollouts && rp.collision_model != CollisionModel::kHypothesis) rp.model = "fast";
  return ScorePolicies(belief, candidates, RolloutMatrix(belief, candidates, ctx, rp), p_);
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
  RolloutParams rp = p_.rollout;
  if (ctx.fast_rollouts && rp.collision_model != CollisionModel::kHypothesis) rp.model = "fast";
  ValidateRolloutParams(rp);
  const bool fast = rp.model == "fast";
  const std::size_t m = belief.size();
  const std::vector<CandidateJob> jobs = CandidateJobs(belief, targets, ctx, p_);  // GenerateCandidates' order
  std::vector<CandidatePolicy> slots(jobs.size());
  std::vector<char> ok(jobs.size(), 0);
  std::vector<std::vector<RolloutResult>> rollouts(jobs.size());
  PipelineTimes times;
  ctx.executor->Pipeline(
      jobs.size(),
      [&](std::size_t k) -> std::size_t {
        const CandidateJob& job = jobs[k];
        ok[k] =
            PlanCandidate(belief, job.mode, job.target_node, ctx, p_, &slots[k], job.target_rank, job.variant) ? 1 : 0;
        if (!ok[k]) return 0;
        rollouts[k].resize(m);
        return fast ? 1 : m;
      },
      [&](std::size_t k, std::size_t t) {
        if (fast)
          RolloutAllHypotheses(belief, slots[k].controls, ctx.models, *ctx.gmm, rp, rollouts[k].data());
        else
          rollouts[k][t] = RolloutPolicy(belief, slots[k].controls, t, ctx.models, *ctx.gmm, rp);
      },
      &times);
  PlanResult r;
  std::vector<RolloutResult> matrix;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (!ok[k]) continue;
    r.candidates.push_back(std::move(slots[k]));
    matrix.insert(matrix.end(), rollouts[k].begin(), rollouts[k].end());
  }
  r.choice = ScorePolicies(belief, r.candidates, std::move(matrix), p_);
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
  c.informative = true;  // Remark 1: any candidate will do; nothing is evaluated
  return c;
}

namespace {
Nbm3pParams OneSourceMode(Nbm3pParams p) {
  p.max_candidate_modes = 1;
  p.candidates_per_mode = 1;
  return p;
}
}  // namespace

MostLikelyPlanner::MostLikelyPlanner(Nbm3pParams params) : nbm3p_(OneSourceMode(std::move(params))) {}

PolicyChoice MostLikelyPlanner::ChoosePolicy(const GaussianMixture& belief,
                                             const std::vector<CandidatePolicy>& candidates,
                                             const PlanningContext& /*ctx*/) const {
  PolicyChoice c;
  c.modes = static_cast<int>(belief.size());
  if (candidates.empty()) return c;
  c.best = 0;
  c.scores.assign(candidates.size(), 0.0);
  c.informative = true;  // its target tells the heaviest mode apart; nothing is evaluated
  return c;
}

const ParamDecls<Nbm3pParams>& Nbm3pParamDecls() {
  static const ParamDecls<Nbm3pParams> decls = [] {
    ParamDecls<Nbm3pParams> d;
    d.Int("candidates_per_mode", "", 1, 64,
          "RRT* candidates per mode, each from its own stream (1: the paper's one per mode)",
          &Nbm3pParams::candidates_per_mode);
    d.Bool("align_final_heading", "turn to the target node's heading at the end of a policy",
           &Nbm3pParams::align_final_heading);
    // --- Targets, candidates and the choice (Algorithms 4 and 5; robustness rules) ---
    d.Enum<TargetRule>(
        "target_rule",
        {{"distinguishing", TargetRule::kDistinguishing}, {"uniqueness_graph", TargetRule::kUniquenessGraph}},
        "distinguishing: the node that tells the most mode weight apart (planning/distinguishing_targets.hpp); "
        "uniqueness_graph: Algorithm 4",
        &Nbm3pParams::target_rule);
    d.Enum<PolicySelection>(
        "selection", {{"chance_constrained", PolicySelection::kChanceConstrained}, {"paper", PolicySelection::kPaper}},
        "chance_constrained: the most informative policy whose collision risk is within max_collision_risk; paper: "
        "Algorithm 5, sum of w x (gain - c_fail / k)",
        &Nbm3pParams::selection);
    d.Enum<InformationMeasure>(
        "information",
        {{"modes_then_entropy", InformationMeasure::kModeCountThenEntropy},
         {"modes", InformationMeasure::kModeCount},
         {"entropy", InformationMeasure::kWeightEntropy}},
        "what a rollout counts: modes removed (ties broken by the drop of the weights' entropy), modes only, or the "
        "entropy drop",
        &Nbm3pParams::information);
    d.Real("max_collision_risk", "", 0, 1,
           "chance_constrained: largest weight of hypotheses whose own robot may collide",
           &Nbm3pParams::max_collision_risk).Probe("0.5");
    d.Int("targets_per_mode", "targets", 1, 1000, "candidates per mode: its best targets",
          &Nbm3pParams::targets_per_mode);
    d.Bool("skip_visited_targets", "do not send a mode again to a target it reached without progress",
           &Nbm3pParams::skip_visited_targets);
    d.Int("max_candidate_modes", "modes", 0, 1000000,
          "plan candidates from at most this many (heaviest, spread-out) modes (0: all)",
          &Nbm3pParams::max_candidate_modes);
    d.Real("candidate_spacing_m", "m", 0, 1e6, "candidate source modes at least this far apart ...",
           &Nbm3pParams::candidate_spacing_m).Probe("50");
    d.Real("candidate_spacing_rad", "rad", 0, kPi, "... or this far apart in heading",
           &Nbm3pParams::candidate_spacing_rad).Probe("3");
    return d;
  }();
  return decls;
}

}  // namespace m3p
