// Dynamic programming over the FIRM roadmap (value iteration) and the node path of its policy.

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/firm/firm.hpp"

namespace m3p {

namespace {

constexpr int kMaxValueIterations = 100000;
constexpr double kValueTolerance = 1e-12;  ///< relative change of every cost-to-go that counts as converged

/// The Bellman backup of node i under cost-to-go J; writes the minimising edge (-1: none usable).
/// Edges that never succeed (p = 0) or lead to a node without a finite cost-to-go are not usable; ties go
/// to the lowest edge index.
double Backup(const FirmRoadmap& roadmap, const std::vector<double>& j, int i, double failure_cost,
              bool continue_timeouts, int* best_edge) {
  double best = std::numeric_limits<double>::infinity();
  *best_edge = -1;
  for (int e : roadmap.out_edges[i]) {
    const FirmEdge& edge = roadmap.edges[e];
    // The probability of arriving at edge.to: success, and under kContinue a timeout as well.
    const double arrive = continue_timeouts ? std::clamp(1.0 - edge.collision_prob, 0.0, 1.0) : edge.success_prob;
    if (arrive <= 0.0 || !std::isfinite(j[edge.to])) continue;
    const double q = edge.cost + arrive * j[edge.to] + (1.0 - arrive) * failure_cost;
    if (q < best) {
      best = q;
      *best_edge = e;
    }
  }
  return best;
}

}  // namespace

// Jacobi value iteration from J = +inf (0 at the goal). The Bellman operator is monotone and the first
// backup lowers J, so the iterates decrease monotonically to the fixed point; nodes that cannot
// reach the goal keep J = +inf and next_edge = -1.
int EdgeStepLimit(int nominal_steps, const FirmParams& params) {
  return static_cast<int>(std::ceil(params.edge_step_factor * nominal_steps)) + params.stabilizer_step_limit;
}

FirmPolicy SolveFirmPolicy(const FirmRoadmap& roadmap, int goal, const FirmParams& params) {
  return SolveFirmPolicy(roadmap, goal, params.failure_cost,
                         params.stabilizer_timeout == FirmParams::TimeoutPolicy::kContinue);
}

FirmPolicy SolveFirmPolicy(const FirmRoadmap& roadmap, int goal, double failure_cost, bool continue_timeouts) {
  const int n = static_cast<int>(roadmap.nodes.size());
  M3P_CHECK(goal >= 0 && goal < n, "FIRM policy goal is not a node of the roadmap");
  M3P_CHECK(roadmap.out_edges.size() == roadmap.nodes.size(), "FIRM roadmap is not indexed (call Index())");
  FirmPolicy policy;
  policy.goal = goal;
  std::vector<double> j(n, std::numeric_limits<double>::infinity());
  j[goal] = 0.0;
  std::vector<double> next(j);
  int unused = -1;
  for (int it = 0; it < kMaxValueIterations; ++it) {
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      if (i == goal) continue;
      next[i] = Backup(roadmap, j, i, failure_cost, continue_timeouts, &unused);
      if (next[i] != j[i] && !(std::abs(next[i] - j[i]) <= kValueTolerance * (1.0 + std::abs(next[i])))) changed = true;
    }
    j.swap(next);
    policy.iterations = it + 1;
    if (!changed) break;
  }
  policy.next_edge.assign(n, -1);
  for (int i = 0; i < n; ++i)
    if (i != goal) Backup(roadmap, j, i, failure_cost, continue_timeouts, &policy.next_edge[i]);
  policy.cost_to_go = std::move(j);
  return policy;
}

std::vector<int> PolicyPath(const FirmRoadmap& roadmap, const FirmPolicy& policy, int start) {
  const int n = static_cast<int>(roadmap.nodes.size());
  if (start < 0 || start >= n || policy.next_edge.size() != roadmap.nodes.size()) return {};
  std::vector<char> visited(n, 0);
  std::vector<int> path{start};
  visited[start] = 1;
  for (int node = start; node != policy.goal;) {
    const int e = policy.next_edge[node];
    if (e < 0) return {};
    node = roadmap.edges[e].to;
    if (visited[node]) return {};  // a cycle: the policy does not reach the goal from here
    visited[node] = 1;
    path.push_back(node);
  }
  return path;
}

}  // namespace m3p
