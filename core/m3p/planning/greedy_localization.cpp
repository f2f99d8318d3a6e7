#include "m3p/planning/greedy_localization.hpp"

#include <chrono>

#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;

// The decision that drives the robot to node `n` of the search.
Decision DriveTo(const GaussianMixture& belief, const LocalSearchResult& search, int n, const PlanningContext& ctx,
                 const char* kind, double information) {
  Decision d;
  d.record.kind = kind;
  const int source = static_cast<int>(belief.MostLikely());
  d.candidates.push_back(MotionPolicy(*ctx.models.motion, source, belief[source].g.mean,
                                      LocalPathControls(search, n, ctx.models.motion->params()),
                                      search.nodes[n].length_m));
  d.choice = SingleChoice(static_cast<int>(belief.size()), information, information, search.nodes[n].risk,
                          information > 0.0);
  d.accepted = search.CollidingLabels(belief, n);
  return d;
}

Decision NoMotion(const char* kind) {
  Decision d;
  d.record.kind = kind;
  d.verdict = Verdict::kUnsolvable;
  d.unsolvable_reason = "no_admissible_motion";
  return d;
}

// The node farthest from the robot (then fewest turns, then first settled): where to go when nothing
// in reach tells the hypotheses apart.
int Farthest(const LocalSearchResult& s) {
  int best = -1;
  for (std::size_t n = 1; n < s.nodes.size(); ++n) {
    if (best < 0 || s.nodes[n].length_m > s.nodes[best].length_m + 1e-9 ||
        (std::abs(s.nodes[n].length_m - s.nodes[best].length_m) <= 1e-9 && s.nodes[n].turns < s.nodes[best].turns))
      best = static_cast<int>(n);
  }
  return best >= 0 && s.nodes[best].length_m > 0.0 ? best : -1;
}

}  // namespace

const ParamDecls<EntropyGreedyParams>& EntropyGreedyParamDecls() {
  static const ParamDecls<EntropyGreedyParams> decls = [] {
    ParamDecls<EntropyGreedyParams> d;
    d.Real("travel_cost_per_m", "1/m", 0, 1e6,
           "weight of the travel against the expected entropy (nats per metre; Burgard et al.'s action cost)",
           &EntropyGreedyParams::travel_cost_per_m)
        .Probe("1");
    return d;
  }();
  return decls;
}

Decision NearestInformativePlanner::Decide(const Belief& beliefs, const PlanningContext& ctx,
                                           const DecisionState& /*state*/) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const Clock::time_point t0 = Clock::now();
  const LocalSearchResult s = SearchLocalPaths(belief, ctx.models, p_.search, p_.measurement, p_.max_collision_risk,
                                               p_.bump_sensing, *ctx.executor);
  // Nodes are settled in order of path length: the first that tells two hypotheses apart.
  int chosen = -1;
  for (std::size_t n = 1; n < s.nodes.size() && chosen < 0; ++n)
    if (s.nodes[n].groups > 1) chosen = static_cast<int>(n);
  const bool informative = chosen >= 0;
  // Nothing in reach tells anything apart: beyond the budget, the farthest node sees new places; an
  // exhaustive search that found nothing is an honest end.
  if (!informative) chosen = s.truncated ? Farthest(s) : -1;
  if (chosen < 0) return NoMotion("nearest_informative");
  Decision d = DriveTo(belief, s, chosen, ctx, "nearest_informative",
                       informative ? s.entropy_now - s.nodes[chosen].expected_entropy : 0.0);
  d.record.targets_s = Seconds(t0, Clock::now());
  return d;
}

Decision EntropyGreedyPlanner::Decide(const Belief& beliefs, const PlanningContext& ctx,
                                      const DecisionState& /*state*/) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const Clock::time_point t0 = Clock::now();
  const LocalSearchResult s = SearchLocalPaths(belief, ctx.models, p_.search, p_.measurement, p_.max_collision_risk,
                                               p_.bump_sensing, *ctx.executor);
  // argmin E[H(b') | path] + lambda x length, over the paths that reduce the expected entropy at all.
  int chosen = -1;
  double best = 0.0;
  constexpr double kTie = 1e-9;
  for (std::size_t n = 1; n < s.nodes.size(); ++n) {
    const LocalNode& node = s.nodes[n];
    if (!(node.expected_entropy < s.entropy_now - kTie)) continue;
    const double score = node.expected_entropy + e_.travel_cost_per_m * node.length_m;
    if (chosen < 0 || score < best - kTie) {
      chosen = static_cast<int>(n);
      best = score;
    }
  }
  const bool informative = chosen >= 0;
  if (!informative) chosen = s.truncated ? Farthest(s) : -1;
  if (chosen < 0) return NoMotion("entropy_greedy");
  Decision d = DriveTo(belief, s, chosen, ctx, "entropy_greedy",
                       informative ? s.entropy_now - s.nodes[chosen].expected_entropy : 0.0);
  d.record.targets_s = Seconds(t0, Clock::now());
  return d;
}

Decision RandomWalkPlanner::Decide(const Belief& beliefs, const PlanningContext& ctx,
                                   const DecisionState& state) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const Clock::time_point t0 = Clock::now();
  ExplorationParams xp = xp_;
  xp.blocked_ahead = state.last_step_bumped;
  const ExplorationChoice xc = ChooseExplorationMotion(belief, ctx.models, xp, mp_, *ctx.executor);
  std::vector<int> admissible;
  for (std::size_t i = 0; i < xc.motions.size(); ++i)
    if (xc.motions[i].risk <= xp.max_collision_risk + 1e-12 && !xc.motions[i].controls.empty() &&
        !(xp.blocked_ahead && std::abs(xc.motions[i].turn_rad) < 1e-9))
      admissible.push_back(static_cast<int>(i));
  Decision d;
  d.record.kind = "random_walk";
  d.record.rollouts_s = Seconds(t0, Clock::now());
  d.exploratory = true;
  if (admissible.empty()) {
    d.verdict = Verdict::kUnsolvable;
    d.unsolvable_reason = "no_admissible_motion";
    return d;
  }
  Rng rng(ctx.seed, StreamPurpose::kBaseline, {static_cast<std::uint64_t>(ctx.replan_index), 1});
  const ExplorationMotion& mo = xc.motions[admissible[rng.UniformInt(admissible.size())]];
  const int source = static_cast<int>(belief.MostLikely());
  d.candidates.push_back(MotionPolicy(*ctx.models.motion, source, belief[source].g.mean, mo.controls, mo.drive_m));
  d.choice = SingleChoice(static_cast<int>(belief.size()), mo.information, mo.information, mo.risk,
                          mo.information > 0.0);
  d.uninformative = !(mo.information > 0.0);
  return d;
}

}  // namespace m3p
