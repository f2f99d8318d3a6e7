// m3p's own RRT* (RrtStarParams::backend = "native"): the algorithm of Karaman and Frazzoli as OMPL's
// RRTstar runs it with m3p's settings (k-nearest rewiring, delayed collision checking, goal bias,
// path-length objective in the weighted SE(2) metric, an iteration budget), without OMPL's virtual
// state spaces, GNAT and cost objects: a uniform grid over (x, y) answers nearest and k-nearest
// queries exactly, states are plain structs, and the tree lives in one vector. It draws from the same
// m3p::Rng stream design, so its results are a function of the stream key, but not the same numbers
// as the OMPL backend (the two consume their streams differently).
//
//   for each iteration:
//     q = goal with probability goal_bias, else uniform over the bounds (x, y, heading);
//     n = nearest(q); q = n + min(1, range / d(n, q)) (q - n)  (straight in R^2, shortest arc in SO(2));
//     skip unless the motion n -> q is valid;
//     N = the k = ceil(k_rrt log(|V| + 1)) nearest nodes closer than the range (no motion is longer
//         than the range), k_rrt = rewire_factor 2^4 e (1 + 1/3) (OMPL's constant for SE(2); with
//         m3p's rewire factor that is every node within the range until the tree is large);
//     parent = the node of N with the lowest cost(v) + d(v, q) whose motion to q is valid
//              (checked in that order: delayed collision checking);
//     rewire: every v in N with cost(q) + d(q, v) < cost(v) and a valid motion q -> v takes q as its
//             parent (its subtree's costs drop with it);
//     q is a goal node when d(q, goal) <= goal_tolerance.
//   The solution is the cheapest goal node's branch. d(a, b) = |p_a - p_b| + heading_weight |theta_a - theta_b|.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "m3p/common/rng.hpp"
#include "m3p/planning/rrt_star.hpp"

namespace m3p {
namespace {

struct State {
  double x, y, th;
};

struct Node {
  State s;
  int parent;
  double cost;
  int first_child = -1, next_sibling = -1;
};

double AngleDistance(double a, double b) {
  const double d = std::abs(a - b);
  return d > kPi ? 2.0 * kPi - d : d;
}

// The grid that answers exact (k-)nearest queries over the tree in the weighted SE(2) metric. The
// planar distance is a lower bound of the metric, so a ring of cells farther than the current k-th
// best can stop the search.
class NodeGrid {
 public:
  void Reset(const Bounds& b, double cell_m) {
    x0_ = b.x_min;
    y0_ = b.y_min;
    cell_ = cell_m;
    nx_ = std::max(1, static_cast<int>(std::ceil(b.Width() / cell_)));
    ny_ = std::max(1, static_cast<int>(std::ceil(b.Height() / cell_)));
    if (cells_.size() < static_cast<std::size_t>(nx_) * ny_) cells_.resize(static_cast<std::size_t>(nx_) * ny_);
    for (std::size_t i = 0; i < static_cast<std::size_t>(nx_) * ny_; ++i) cells_[i].clear();
    bx0_ = by0_ = std::numeric_limits<int>::max();
    bx1_ = by1_ = std::numeric_limits<int>::min();
  }
  void Add(int index, const State& s) {
    const int ix = CellX(s.x), iy = CellY(s.y);
    cells_[static_cast<std::size_t>(iy) * nx_ + ix].push_back(index);
    bx0_ = std::min(bx0_, ix);
    bx1_ = std::max(bx1_, ix);
    by0_ = std::min(by0_, iy);
    by1_ = std::max(by1_, iy);
  }

  // The k nearest nodes to q among those closer than `radius` (fewer when there are fewer), by
  // (distance, index), ascending.
  template <typename DistFn>
  void Nearest(const State& q, std::size_t k, double radius, const DistFn& dist,
               std::vector<std::pair<double, int>>* out) const {
    out->clear();
    const int cx = CellX(q.x), cy = CellY(q.y);
    const int reach = static_cast<int>(std::ceil(radius / cell_)) + 1;
    for (int iy = std::max(0, cy - reach); iy <= std::min(ny_ - 1, cy + reach); ++iy)
      for (int ix = std::max(0, cx - reach); ix <= std::min(nx_ - 1, cx + reach); ++ix)
        for (int i : cells_[static_cast<std::size_t>(iy) * nx_ + ix]) {
          const double d = dist(i);
          if (d < radius) out->emplace_back(d, i);
        }
    if (k < out->size()) {
      std::nth_element(out->begin(), out->begin() + (k - 1), out->end());
      out->resize(k);
    }
    std::sort(out->begin(), out->end());
  }

  // The nearest node to q (the tree is not empty), by (distance, index): rings of cells around q,
  // only within the box of occupied cells, until the ring is farther than the best so far or holds
  // the whole box.
  template <typename DistFn>
  std::pair<double, int> Nearest(const State& q, const DistFn& dist) const {
    std::pair<double, int> best(std::numeric_limits<double>::infinity(), -1);
    const int cx = CellX(q.x), cy = CellY(q.y);
    auto visit = [&](int ix, int iy) {
      for (int i : cells_[static_cast<std::size_t>(iy) * nx_ + ix]) best = std::min(best, std::make_pair(dist(i), i));
    };
    for (int r = 0;; ++r) {
      // Every point of a cell in ring r is at least (r - 1) cells away from q in x or y.
      if (best.second >= 0 && r >= 1 && best.first < (r - 1) * cell_) break;
      const int ylo = cy - r, yhi = cy + r, xlo = cx - r, xhi = cx + r;
      for (int iy = std::max(by0_, ylo); iy <= std::min(by1_, yhi); ++iy) {
        if (iy == ylo || iy == yhi) {
          for (int ix = std::max(bx0_, xlo); ix <= std::min(bx1_, xhi); ++ix) visit(ix, iy);
        } else {
          if (xlo >= bx0_) visit(xlo, iy);
          if (xhi <= bx1_ && xhi != xlo) visit(xhi, iy);
        }
      }
      if (xlo <= bx0_ && xhi >= bx1_ && ylo <= by0_ && yhi >= by1_) break;  // the ring holds every node
    }
    return best;
  }

 private:
  int CellX(double x) const { return std::clamp(static_cast<int>((x - x0_) / cell_), 0, nx_ - 1); }
  int CellY(double y) const { return std::clamp(static_cast<int>((y - y0_) / cell_), 0, ny_ - 1); }

  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 1, ny_ = 1;
  int bx0_ = 0, bx1_ = -1, by0_ = 0, by1_ = -1;  // box of the occupied cells
  std::vector<std::vector<int>> cells_;
};

// Per-thread scratch reused across plans.
struct NativeScratch {
  std::vector<Node> nodes;
  NodeGrid grid;
  std::vector<std::pair<double, int>> near, order;
  std::vector<signed char> valid;
  std::vector<int> goal_nodes, stack;
};

}  // namespace

PlannedPath PlanRrtStarNativeOnce(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                                  const RrtStarParams& params, int iterations, std::uint64_t stream_key) {
  PlannedPath out;
  const PlanValidity validity = MakePlanValidity(map, robot_radius_m, start, params);
  if (!validity.StateValid(Position(start)) || !validity.StateValid(Position(goal))) return out;
  const Bounds& b = map.bounds();
  const double w = params.heading_weight;
  auto dist = [w](const State& a, const State& c) {
    return std::sqrt((a.x - c.x) * (a.x - c.x) + (a.y - c.y) * (a.y - c.y)) + w * AngleDistance(a.th, c.th);
  };
  auto motion_valid = [&](const State& a, const State& c) {
    return validity.MotionValid(Vec2(a.x, a.y), Vec2(c.x, c.y));
  };
  const double range = params.range_m > 0.0 ? params.range_m : 0.2 * std::hypot(b.Width(), b.Height());
  // OMPL's constant for k-nearest RRT* (k_rrt > 2^(d + 1) e (1 + 1/d), d = 3 for SE(2)).
  const double k_rrt = params.rewire_factor * 16.0 * std::numbers::e * (1.0 + 1.0 / 3.0);
  const State goal_state{goal[0], goal[1], goal[2]};

  thread_local NativeScratch s;
  s.nodes.clear();
  s.goal_nodes.clear();
  s.grid.Reset(b, std::max(0.25, 0.5 * range));
  s.nodes.push_back({{start[0], start[1], start[2]}, -1, 0.0});
  s.grid.Add(0, s.nodes[0].s);
  if (dist(s.nodes[0].s, goal_state) <= params.goal_tolerance) s.goal_nodes.push_back(0);

  Rng rng(stream_key);
  int done = 0;
  for (; done < iterations; ++done) {
    State q;
    if (rng.Uniform01() < params.goal_bias) {
      q = goal_state;
    } else {
      q.x = rng.Uniform(b.x_min, b.x_max);
      q.y = rng.Uniform(b.y_min, b.y_max);
      q.th = rng.Uniform(-kPi, kPi);
    }
    const auto [d, nearest] = s.grid.Nearest(q, [&](int i) { return dist(s.nodes[i].s, q); });
    const State from = s.nodes[nearest].s;
    if (d <= 0.0) continue;
    if (d > range) {
      const double t = range / d;
      q.x = from.x + t * (q.x - from.x);
      q.y = from.y + t * (q.y - from.y);
      q.th = WrapAngle(from.th + t * WrapAngle(q.th - from.th));
    }
    if (!validity.StateValid(Vec2(q.x, q.y)) || !motion_valid(from, q)) continue;

    const std::size_t k =
        static_cast<std::size_t>(std::ceil(k_rrt * std::log(static_cast<double>(s.nodes.size() + 1))));
    // Neighbours are the k nearest, and (as in OMPL's k-nearest RRT*) a motion is never longer than
    // the range, so only nodes closer than the range can be connected: the k nearest of those.
    s.grid.Nearest(
        q, k, range, [&](int i) { return dist(s.nodes[i].s, q); }, &s.near);
    bool has_nearest = false;
    for (const auto& [dn, v] : s.near) has_nearest = has_nearest || v == nearest;
    if (!has_nearest) s.near.emplace_back(dist(from, q), nearest);  // steered to about `range` from it
    // Delayed collision checking: candidates by cost through them, the first valid one wins.
    s.order.clear();
    for (std::size_t i = 0; i < s.near.size(); ++i)
      s.order.emplace_back(s.nodes[s.near[i].second].cost + s.near[i].first, static_cast<int>(i));
    std::sort(s.order.begin(), s.order.end());
    s.valid.assign(s.near.size(), 0);
    int parent = -1;
    double parent_cost = 0.0;
    for (const auto& [c, i] : s.order) {
      const int v = s.near[i].second;
      const bool ok = v == nearest || motion_valid(s.nodes[v].s, q);
      s.valid[i] = ok ? 1 : -1;
      if (ok) {
        parent = v;
        parent_cost = c;
        break;
      }
    }
    if (parent < 0) continue;  // cannot happen: the nearest is among the neighbours and valid
    const int qi = static_cast<int>(s.nodes.size());
    s.nodes.push_back({q, parent, parent_cost});
    s.nodes[qi].next_sibling = s.nodes[parent].first_child;
    s.nodes[parent].first_child = qi;
    s.grid.Add(qi, q);
    if (dist(q, goal_state) <= params.goal_tolerance) s.goal_nodes.push_back(qi);

    // Rewire the neighbourhood through q.
    for (std::size_t i = 0; i < s.near.size(); ++i) {
      const int v = s.near[i].second;
      if (v == parent) continue;
      const double through = s.nodes[qi].cost + s.near[i].first;
      if (!(through < s.nodes[v].cost)) continue;
      if (s.valid[i] == 0) s.valid[i] = motion_valid(q, s.nodes[v].s) ? 1 : -1;
      if (s.valid[i] < 0) continue;
      // Unlink v from its parent's children, link it under q, lower its subtree's costs.
      const int old_parent = s.nodes[v].parent;
      int* link = &s.nodes[old_parent].first_child;
      while (*link != v) link = &s.nodes[*link].next_sibling;
      *link = s.nodes[v].next_sibling;
      s.nodes[v].parent = qi;
      s.nodes[v].next_sibling = s.nodes[qi].first_child;
      s.nodes[qi].first_child = v;
      const double delta = through - s.nodes[v].cost;
      s.stack.assign(1, v);
      while (!s.stack.empty()) {
        const int x = s.stack.back();
        s.stack.pop_back();
        s.nodes[x].cost += delta;
        for (int c = s.nodes[x].first_child; c >= 0; c = s.nodes[c].next_sibling) s.stack.push_back(c);
      }
    }
  }
  out.tree_size = done;
  int best = -1;
  for (int g : s.goal_nodes)
    if (best < 0 || s.nodes[g].cost < s.nodes[best].cost) best = g;
  if (best < 0) return out;
  out.solved = true;
  out.cost = s.nodes[best].cost;
  for (int v = best; v >= 0; v = s.nodes[v].parent)
    out.waypoints.emplace_back(s.nodes[v].s.x, s.nodes[v].s.y, s.nodes[v].s.th);
  std::reverse(out.waypoints.begin(), out.waypoints.end());
  return out;
}

}  // namespace m3p
