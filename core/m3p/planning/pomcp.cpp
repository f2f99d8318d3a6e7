#include "m3p/planning/pomcp.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>

#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;

struct Action {
  double turn_rad = 0.0;
  double drive_m = 0.0;
  std::vector<Control> controls;
  std::vector<int> checks;
  double cost = 0.0;  // cost_per_m x drive + cost_per_action
};

// What the POMDP shares across a decision's trees (read only while they run).
struct Problem {
  const Models* models = nullptr;
  const PomcpParams* p = nullptr;
  std::vector<Action> actions;
  std::vector<int> root_actions;  // admissible at the root (the risk bound, a bump ahead)
  std::vector<Pose> start;        // per state (kept hypothesis), its mean
  std::vector<double> weight;     // normalised over the kept hypotheses
  std::vector<VisibilityMargins> margins;
  double radius = 0.0;
  bool bump_sensing = false;
  int straight = -1;  // the longest drive without a turn (the rollouts' preferred action)
};

// The group of hypotheses one action's outcome leaves in play.
struct Child {
  int node = -1;          // -1: terminal (the truth collided, no bumper)
  bool collided = false;
  double weight = 0.0;    // of the hypotheses in the group
};

struct ActionStats {
  int visits = 0;
  double value_sum = 0.0;
  bool expanded = false;
  std::vector<Child> children;
  std::vector<int> child_of;  // per hypothesis of the node (in its order), its child
};

// A history: the hypotheses consistent with it (ascending state indices) and where each now is.
struct Node {
  std::vector<int> states;
  std::vector<Pose> poses;
  double weight = 0.0;
  int visits = 0;
  std::vector<ActionStats> acts;
};

// One outcome of following a primitive, for grouping.
struct Outcome {
  std::uint64_t signature = 0;
  bool collided = false;
  Pose end = Pose::Zero();
};

Outcome Follow(const Problem& pb, int state, const Pose& from, const Action& a) {
  const PrimitiveOutcome o =
      FollowPrimitive(*pb.models, from, pb.margins[state], a.controls, a.checks, pb.radius, pb.bump_sensing);
  Outcome out;
  out.signature = o.signature;
  out.collided = o.collides && !pb.bump_sensing;  // with a bumper a contact is an observation
  out.end = o.end;
  return out;
}

class Tree {
 public:
  Tree(const Problem& pb, Rng rng) : pb_(pb), rng_(rng) {
    Node root;
    root.states.resize(pb.start.size());
    std::iota(root.states.begin(), root.states.end(), 0);
    root.poses = pb.start;
    root.weight = 1.0;
    root.acts.resize(pb.actions.size());
    nodes_.push_back(std::move(root));
  }

  void Run(int simulations) {
    // Cumulative weights: the root's states drawn with their weights.
    std::vector<double> cum(pb_.weight.size());
    std::partial_sum(pb_.weight.begin(), pb_.weight.end(), cum.begin());
    for (int s = 0; s < simulations; ++s) {
      const double u = rng_.Uniform01() * cum.back();
      const int state = static_cast<int>(std::min<std::size_t>(
          std::upper_bound(cum.begin(), cum.end(), u) - cum.begin(), cum.size() - 1));
      Simulate(0, state, 0);
    }
  }

  const Node& root() const { return nodes_[0]; }
  std::size_t size() const { return nodes_.size(); }

 private:
  // Position of `state` among the node's states (it is there: the simulation follows its own group).
  static std::size_t IndexOf(const Node& n, int state) {
    return static_cast<std::size_t>(std::lower_bound(n.states.begin(), n.states.end(), state) - n.states.begin());
  }

  void Expand(int node_id, int a) {
    const Action& act = pb_.actions[a];
    std::vector<Outcome> out(nodes_[node_id].states.size());
    for (std::size_t k = 0; k < out.size(); ++k)
      out[k] = Follow(pb_, nodes_[node_id].states[k], nodes_[node_id].poses[k], act);
    // Groups in order of first appearance (deterministic); the collided ones form one terminal group.
    std::vector<std::pair<std::uint64_t, int>> keys;  // (signature, child index)
    int collided_child = -1;
    ActionStats stats;
    stats.child_of.resize(out.size());
    std::vector<Node> fresh;
    for (std::size_t k = 0; k < out.size(); ++k) {
      const Node& n = nodes_[node_id];
      int c = -1;
      if (out[k].collided) {
        if (collided_child < 0) {
          collided_child = static_cast<int>(stats.children.size());
          Child ch;
          ch.collided = true;
          stats.children.push_back(ch);
          fresh.emplace_back();
        }
        c = collided_child;
      } else {
        for (const auto& [sig, idx] : keys)
          if (sig == out[k].signature) c = idx;
        if (c < 0) {
          c = static_cast<int>(stats.children.size());
          keys.emplace_back(out[k].signature, c);
          stats.children.emplace_back();
          fresh.emplace_back();
        }
        fresh[c].states.push_back(n.states[k]);
        fresh[c].poses.push_back(out[k].end);
      }
      stats.children[c].weight += pb_.weight[n.states[k]];
      stats.child_of[k] = c;
    }
    for (std::size_t c = 0; c < stats.children.size(); ++c) {
      if (stats.children[c].collided) continue;
      fresh[c].weight = stats.children[c].weight;
      fresh[c].acts.resize(pb_.actions.size());
      stats.children[c].node = static_cast<int>(nodes_.size());
      nodes_.push_back(std::move(fresh[c]));
    }
    stats.expanded = true;
    nodes_[node_id].acts[a] = std::move(stats);
  }

  int Select(int node_id, int depth) {
    const Node& n = nodes_[node_id];
    const int na = static_cast<int>(pb_.actions.size());
    std::vector<int> allowed;
    if (depth == 0) {
      allowed = pb_.root_actions;
    } else {
      allowed.resize(na);
      std::iota(allowed.begin(), allowed.end(), 0);
    }
    std::vector<int> untried;
    for (int a : allowed)
      if (n.acts[a].visits == 0) untried.push_back(a);
    if (!untried.empty()) return untried[rng_.UniformInt(untried.size())];
    int best = allowed[0];
    double best_v = -std::numeric_limits<double>::infinity();
    const double log_n = std::log(std::max(1, n.visits));
    for (int a : allowed) {
      const ActionStats& s = n.acts[a];
      const double v = s.value_sum / s.visits + pb_.p->ucb_c * std::sqrt(log_n / s.visits);
      if (v > best_v) {
        best_v = v;
        best = a;
      }
    }
    return best;
  }

  // The immediate reward of the truth `state` taking action a at node n, and where it leads.
  double Step(int node_id, int a, int state, int* child_node, bool* terminal) {
    const Node& n = nodes_[node_id];
    const ActionStats& s = n.acts[a];
    const Child& c = s.children[s.child_of[IndexOf(n, state)]];
    double r = -pb_.actions[a].cost;
    *child_node = c.node;
    if (c.collided) {
      *terminal = true;
      return r - pb_.p->collision_penalty;
    }
    const Node& next = nodes_[c.node];
    r += pb_.p->elimination_reward * (n.weight - next.weight);
    *terminal = next.states.size() <= 1;
    if (*terminal) r += pb_.p->localization_reward;
    return r;
  }

  double Simulate(int node_id, int state, int depth) {
    if (depth >= pb_.p->max_depth || nodes_[node_id].states.size() <= 1) return 0.0;
    const int a = Select(node_id, depth);
    const bool first = !nodes_[node_id].acts[a].expanded;
    if (first) Expand(node_id, a);
    int child = -1;
    bool terminal = false;
    const double r = Step(node_id, a, state, &child, &terminal);
    double future = 0.0;
    if (!terminal) future = first ? Rollout(child, state, depth + 1) : Simulate(child, state, depth + 1);
    const double total = r + pb_.p->discount * future;
    Node& n = nodes_[node_id];
    ++n.visits;
    ++n.acts[a].visits;
    n.acts[a].value_sum += total;
    return total;
  }

  // The rollout policy below the tree: straight on as far as a primitive goes with probability
  // rollout_straight, else a uniform primitive; the hypotheses in play filtered by the truth's outcomes.
  double Rollout(int node_id, int state, int depth) {
    std::vector<int> states = nodes_[node_id].states;
    std::vector<Pose> poses = nodes_[node_id].poses;
    double weight = nodes_[node_id].weight;
    double total = 0.0;
    double scale = 1.0;
    for (int d = depth; d < pb_.p->max_depth && states.size() > 1; ++d) {
      const bool straight = pb_.straight >= 0 && rng_.Uniform01() < pb_.p->rollout_straight;
      const Action& act = pb_.actions[straight ? pb_.straight : rng_.UniformInt(pb_.actions.size())];
      const std::size_t me = static_cast<std::size_t>(std::lower_bound(states.begin(), states.end(), state) - states.begin());
      const Outcome truth = Follow(pb_, state, poses[me], act);
      double r = -act.cost;
      if (truth.collided) {
        total += scale * (r - pb_.p->collision_penalty);
        break;
      }
      std::vector<int> keep_s;
      std::vector<Pose> keep_p;
      double kept = 0.0;
      for (std::size_t k = 0; k < states.size(); ++k) {
        const Outcome o = k == me ? truth : Follow(pb_, states[k], poses[k], act);
        if (o.collided || o.signature != truth.signature) continue;
        keep_s.push_back(states[k]);
        keep_p.push_back(o.end);
        kept += pb_.weight[states[k]];
      }
      r += pb_.p->elimination_reward * (weight - kept);
      if (keep_s.size() <= 1) r += pb_.p->localization_reward;
      total += scale * r;
      scale *= pb_.p->discount;
      states = std::move(keep_s);
      poses = std::move(keep_p);
      weight = kept;
    }
    return total;
  }

  const Problem& pb_;
  Rng rng_;
  std::vector<Node> nodes_;
};

}  // namespace

const ParamDecls<PomcpParams>& PomcpParamDecls() {
  static const ParamDecls<PomcpParams> decls = [] {
    ParamDecls<PomcpParams> d;
    d.Int("simulations", "", 1, 100000000, "simulations per decision, over all trees", &PomcpParams::simulations);
    d.Int("trees", "", 1, 4096,
          "independent trees (root parallelisation), merged in order; part of the result, not of the threads",
          &PomcpParams::trees);
    d.Int("max_depth", "primitives", 1, 1000, "primitives per simulation (tree and rollout)", &PomcpParams::max_depth);
    d.Real("ucb_c", "", 0, 1e9, "UCB1 exploration constant (reward units)", &PomcpParams::ucb_c);
    d.Real("discount", "", 0, 1, "discount per primitive", &PomcpParams::discount).Probe("0.5");
    d.Real("localization_reward", "", 0, 1e9, "reward when one hypothesis is left", &PomcpParams::localization_reward);
    d.Real("elimination_reward", "", 0, 1e9, "reward per unit of hypothesis weight ruled out (0: the goal alone)",
           &PomcpParams::elimination_reward).Probe("0");
    d.Real("cost_per_m", "1/m", 0, 1e9, "cost per metre driven", &PomcpParams::cost_per_m);
    d.Real("cost_per_action", "", 0, 1e9, "cost per primitive", &PomcpParams::cost_per_action);
    d.Real("collision_penalty", "", 0, 1e12, "cost of the truth's collision (no bumper)",
           &PomcpParams::collision_penalty);
    d.Real("max_drive_m", "m", 0.01, 1000, "longest drive of a primitive (exploration.drives_m, doubled up to it)",
           &PomcpParams::max_drive_m);
    d.Real("rollout_straight", "", 0, 1,
           "probability that a rollout step drives straight on as far as a primitive goes (else a uniform one)",
           &PomcpParams::rollout_straight);
    d.Int("macro_actions", "", 0, 64,
          "macro-actions: paths to the nearest places that tell two hypotheses apart (0: primitives only)",
          &PomcpParams::macro_actions).Probe("0");
    d.Real("macro_spacing_m", "m", 0, 1000, "macro-actions' places at least this far apart",
           &PomcpParams::macro_spacing_m);
    d.Int("max_hypotheses", "", 1, 1000000, "the heaviest hypotheses kept as the POMDP's states",
          &PomcpParams::max_hypotheses);
    return d;
  }();
  return decls;
}

Decision PomcpPlanner::Decide(const Belief& beliefs, const PlanningContext& ctx, const DecisionState& state) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const Clock::time_point t0 = Clock::now();
  Decision d;
  d.record.kind = "pomcp";

  // The states: the heaviest hypotheses (then in belief order).
  std::vector<int> order(belief.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return belief[a].weight > belief[b].weight; });
  if (order.size() > static_cast<std::size_t>(p_.max_hypotheses)) order.resize(p_.max_hypotheses);
  std::sort(order.begin(), order.end());

  Problem pb;
  pb.models = &ctx.models;
  pb.p = &p_;
  pb.radius = ctx.models.robot_radius_m + xp_.clearance_m;
  pb.bump_sensing = xp_.bump_sensing;
  double total = 0.0;
  for (int i : order) total += belief[i].weight;
  for (int i : order) {
    pb.start.push_back(belief[i].g.mean);
    pb.weight.push_back(total > 0.0 ? belief[i].weight / total : 1.0 / static_cast<double>(order.size()));
    pb.margins.push_back(MarginsFor(belief[i].g.cov, mp_));
  }
  const UnicycleParams& up = ctx.models.motion->params();
  for (double drive : ExplorationDrives(xp_))
    for (double turn : xp_.turns_rad) {
      Action a;
      a.turn_rad = turn;
      a.drive_m = drive;
      a.controls = PrimitiveControls(turn, drive, up);
      if (a.controls.empty()) continue;
      a.checks = PrimitiveCheckSteps(a.controls, drive, up, xp_.checkpoints);
      a.cost = p_.cost_per_m * drive + p_.cost_per_action;
      pb.actions.push_back(std::move(a));
    }

  const std::size_t primitives = pb.actions.size();
  // Macro-actions: the nearest informative places of the hypothesis-relative search, spaced apart.
  if (p_.macro_actions > 0) {
    const LocalSearchResult s =
        SearchLocalPaths(belief, ctx.models, search_, mp_, xp_.max_collision_risk, xp_.bump_sensing, *ctx.executor);
    std::vector<int> chosen;
    for (std::size_t n = 1; n < s.nodes.size() && static_cast<int>(chosen.size()) < p_.macro_actions; ++n) {
      if (s.nodes[n].groups <= 1) continue;
      bool near = false;
      for (int c : chosen)
        near = near || std::hypot(s.nodes[n].rel[0] - s.nodes[c].rel[0], s.nodes[n].rel[1] - s.nodes[c].rel[1]) <
                           p_.macro_spacing_m;
      if (!near) chosen.push_back(static_cast<int>(n));
    }
    for (int n : chosen) {
      Action a;
      a.controls = LocalPathControls(s, n, up);
      if (a.controls.empty()) continue;
      a.turn_rad = a.controls.front()[0] > 0.0 ? 0.0 : 1.0;  // does it start straight on (blocked by a bump)?
      a.drive_m = s.nodes[n].length_m;
      // A view every half metre of driving (and at the end): the places on the way tell things too.
      const int every = std::max(1, static_cast<int>(std::lround(0.5 / (up.v_max_mps * up.dt_s))));
      for (int k = every; k < static_cast<int>(a.controls.size()); k += every) a.checks.push_back(k);
      a.checks.push_back(static_cast<int>(a.controls.size()));
      a.cost = p_.cost_per_m * a.drive_m + p_.cost_per_action;
      pb.actions.push_back(std::move(a));
    }
  }
  for (std::size_t a = 0; a < primitives; ++a)
    if (std::abs(pb.actions[a].turn_rad) < 1e-9 &&
        (pb.straight < 0 || pb.actions[a].drive_m > pb.actions[pb.straight].drive_m))
      pb.straight = static_cast<int>(a);

  // The root's admissible primitives: the weight of the hypotheses whose robot would collide (no
  // bumper) within the risk bound; after a bump, none that drives straight on into the contact.
  std::vector<double> risk(pb.actions.size(), 0.0);
  std::vector<std::vector<int>> colliding(pb.actions.size());
  for (std::size_t a = 0; a < pb.actions.size(); ++a) {
    for (std::size_t k = 0; k < pb.start.size(); ++k)
      if (Follow(pb, static_cast<int>(k), pb.start[k], pb.actions[a]).collided) {
        risk[a] += pb.weight[k];
        colliding[a].push_back(belief[order[k]].label);
      }
    const bool blocked = state.last_step_bumped && std::abs(pb.actions[a].turn_rad) < 1e-9;
    if (risk[a] <= xp_.max_collision_risk + 1e-12 && !blocked) pb.root_actions.push_back(static_cast<int>(a));
  }
  if (pb.root_actions.empty()) {
    d.verdict = Verdict::kUnsolvable;
    d.unsolvable_reason = "no_admissible_motion";
    d.record.targets_s = Seconds(t0, Clock::now());
    return d;
  }

  // Root parallelisation: independent trees, merged in tree order.
  const int trees = std::max(1, p_.trees);
  std::vector<std::vector<std::pair<int, double>>> stats(trees);
  std::vector<std::size_t> sizes(trees, 0);
  trace::Span span("pomcp.trees");
  span.Arg("trees", trees).Arg("states", static_cast<long long>(pb.start.size()));
  ctx.executor->ForEach(static_cast<std::size_t>(trees), 1, [&](std::size_t t) {
    const int sims = p_.simulations / trees + (static_cast<int>(t) < p_.simulations % trees ? 1 : 0);
    Tree tree(pb, Rng(ctx.seed, StreamPurpose::kBaseline,
                      {static_cast<std::uint64_t>(ctx.replan_index), 2, static_cast<std::uint64_t>(t)}));
    tree.Run(sims);
    stats[t].resize(pb.actions.size());
    for (std::size_t a = 0; a < pb.actions.size(); ++a)
      stats[t][a] = {tree.root().acts[a].visits, tree.root().acts[a].value_sum};
    sizes[t] = tree.size();
  });
  std::vector<int> visits(pb.actions.size(), 0);
  std::vector<double> value(pb.actions.size(), 0.0);
  for (int t = 0; t < trees; ++t)
    for (std::size_t a = 0; a < pb.actions.size(); ++a) {
      visits[a] += stats[t][a].first;
      value[a] += stats[t][a].second;
    }
  int best = -1;
  double best_q = -std::numeric_limits<double>::infinity();
  for (int a : pb.root_actions) {
    if (visits[a] == 0) continue;
    const double q = value[a] / visits[a];
    if (best < 0 || q > best_q + 1e-12 || (std::abs(q - best_q) <= 1e-12 && visits[a] > visits[best])) {
      best = a;
      best_q = q;
    }
  }
  if (best < 0) best = pb.root_actions[0];

  const Action& act = pb.actions[best];
  const int source = static_cast<int>(belief.MostLikely());
  d.candidates.push_back(
      MotionPolicy(*ctx.models.motion, source, belief[source].g.mean, act.controls, act.drive_m));
  d.choice = SingleChoice(static_cast<int>(belief.size()), best_q, best_q, risk[best], true);
  d.accepted = colliding[best];
  std::sort(d.accepted.begin(), d.accepted.end());
  d.record.candidates = static_cast<int>(pb.root_actions.size());
  d.record.rollouts_s = Seconds(t0, Clock::now());
  return d;
}

}  // namespace m3p
