#include "m3p/planning/distinguishing_targets.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace m3p {

Pose TransportPose(const Pose& from, const Pose& to, const Pose& v) {
  // v in the frame of `from`.
  const double c = std::cos(from[2]), s = std::sin(from[2]);
  const Vec2 d = Position(v) - Position(from);
  const Vec2 local(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  const double local_heading = WrapAngle(v[2] - from[2]);
  // ... replayed from `to`.
  const double ct = std::cos(to[2]), st = std::sin(to[2]);
  return Pose(to[0] + ct * local.x() - st * local.y(), to[1] + st * local.x() + ct * local.y(),
              WrapAngle(to[2] + local_heading));
}

namespace {

// A pose's noise-free view, as the comparison reads it: every observation out to the full range
// (`full`), and those certain enough to compare (`comparable`): not within the range tolerance of the
// range limit or of the near limit (a landmark there may or may not be seen from an estimated pose).
struct View {
  std::vector<LandmarkObservation> full, comparable;
};

void ViewOf(const LandmarkSensor& sensor, const Pose& x, double range_tolerance_m, View* out) {
  sensor.Observe(x, &out->full);
  const double limit = sensor.params().range_m - range_tolerance_m;
  const SensorParams& sp = sensor.params();
  out->comparable.clear();
  for (const LandmarkObservation& o : out->full)
    if (!(o.range_m > limit || sp.NearTheNearLimit(o.range_m, range_tolerance_m))) out->comparable.push_back(o);
}

// Observations of `x` out to the full range (a landmark of the other view may be matched by one
// near the limit here).
bool Matches(const std::vector<LandmarkObservation>& a, const std::vector<LandmarkObservation>& b, double range_tol,
             double bearing_tol) {
  thread_local std::vector<char> used;
  used.assign(b.size(), 0);
  for (const LandmarkObservation& o : a) {
    bool found = false;
    for (std::size_t k = 0; k < b.size() && !found; ++k) {
      if (used[k] || b[k].id != o.id) continue;
      if (std::abs(b[k].range_m - o.range_m) > range_tol) continue;
      if (std::abs(WrapAngle(b[k].bearing_rad - o.bearing_rad)) > bearing_tol) continue;
      used[k] = 1;
      found = true;
    }
    if (!found) return false;
  }
  return true;
}

// The graph nodes the robot can drive to from `from`: a breadth-first search over a grid of
// `cell_m` cells whose centres keep the robot disk free (4-connected), from the cell of `from`.
std::vector<char> ReachableNodes(const UniquenessGraph& graph, const Models& models, const Pose& from, double cell_m) {
  const Bounds& b = models.map->bounds();
  const int nx = std::max(1, static_cast<int>(std::ceil((b.x_max - b.x_min) / cell_m)));
  const int ny = std::max(1, static_cast<int>(std::ceil((b.y_max - b.y_min) / cell_m)));
  auto cell_of = [&](const Vec2& p, int* ix, int* iy) {
    *ix = std::clamp(static_cast<int>((p.x() - b.x_min) / cell_m), 0, nx - 1);
    *iy = std::clamp(static_cast<int>((p.y() - b.y_min) / cell_m), 0, ny - 1);
  };
  std::vector<signed char> state(static_cast<std::size_t>(nx) * ny, -1);  // -1 unknown, 0 blocked, 1 reached
  auto free_cell = [&](int ix, int iy) {
    signed char& st = state[static_cast<std::size_t>(iy) * nx + ix];
    if (st < 0) {
      const Vec2 c(b.x_min + (ix + 0.5) * cell_m, b.y_min + (iy + 0.5) * cell_m);
      st = models.map->IsDiskFree(c, models.robot_radius_m) ? 2 : 0;  // 2: free, not yet reached
    }
    return st == 2;
  };
  int sx = 0, sy = 0;
  cell_of(Position(from), &sx, &sy);
  std::vector<std::pair<int, int>> queue;
  free_cell(sx, sy);
  state[static_cast<std::size_t>(sy) * nx + sx] = 1;  // the robot is there, whatever the cell centre says
  queue.emplace_back(sx, sy);
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const auto [x, y] = queue[q];
    const int dx[4] = {1, -1, 0, 0}, dy[4] = {0, 0, 1, -1};
    for (int d = 0; d < 4; ++d) {
      const int xx = x + dx[d], yy = y + dy[d];
      if (xx < 0 || yy < 0 || xx >= nx || yy >= ny || !free_cell(xx, yy)) continue;
      state[static_cast<std::size_t>(yy) * nx + xx] = 1;
      queue.emplace_back(xx, yy);
    }
  }
  std::vector<char> reach(graph.size(), 0);
  for (std::size_t v = 0; v < graph.size(); ++v) {
    int ix = 0, iy = 0;
    cell_of(Position(graph.node(static_cast<int>(v))), &ix, &iy);
    reach[v] = state[static_cast<std::size_t>(iy) * nx + ix] == 1;
  }
  return reach;
}

}  // namespace

namespace {

// Each view's certain observations must be explained by the other view's observations (seen out to
// the full range), and the other way round.
bool Differ(const View& a, const View& b, double range_tol, double bearing_tol) {
  return !Matches(a.comparable, b.full, range_tol, bearing_tol) || !Matches(b.comparable, a.full, range_tol, bearing_tol);
}

}  // namespace

bool ViewsDiffer(const LandmarkSensor& sensor, const Pose& a, const Pose& b, const DistinguishParams& params,
                 double extra_m, double extra_rad) {
  const double range_tol = params.range_tolerance_m + extra_m;
  const double bearing_tol = params.bearing_tolerance_rad + extra_rad;
  thread_local View va, vb;
  ViewOf(sensor, a, range_tol, &va);
  ViewOf(sensor, b, range_tol, &vb);
  return Differ(va, vb, range_tol, bearing_tol);
}

std::vector<std::vector<int>> RankDistinguishingTargets(const GaussianMixture& belief, const UniquenessGraph& graph,
                                                        const Models& models, const TargetSelectionParams& targets,
                                                        const DistinguishParams& params, int count,
                                                        const std::vector<std::vector<int>>* excluded,
                                                        const Executor& ex) {
  const std::size_t m = belief.size();
  const std::size_t n = graph.size();
  double total = 0.0;
  for (const Mode& mode : belief.modes()) total += mode.weight;
  std::vector<std::vector<int>> ranked(m);
  struct Scored {
    double weight;
    double d2;
    int node;
  };
  ex.ForEach(m, 1, [&](std::size_t i) {
    std::vector<int> order(n);
    std::vector<Scored> scored;
    View node_view, twin_view;
    const Pose& mu = belief[i].g.mean;
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return (Position(graph.node(a)) - Position(mu)).squaredNorm() <
             (Position(graph.node(b)) - Position(mu)).squaredNorm();
    });
    const std::size_t per_mode =
        m > 1 ? static_cast<std::size_t>(std::max(1, params.max_view_comparisons)) / (m * (m - 1)) : n;
    const std::size_t considered = std::min(n, std::max<std::size_t>(per_mode, 8));
    const std::vector<int>* skip = (excluded && i < excluded->size()) ? &(*excluded)[i] : nullptr;
    scored.clear();
    for (std::size_t k = 0; k < considered; ++k) {
      const int v = order[k];
      if (static_cast<int>(graph.visible(v).size()) < targets.min_visible_landmarks) continue;
      const double d2 = (Position(graph.node(v)) - Position(mu)).squaredNorm();
      if (d2 < targets.min_target_distance_m * targets.min_target_distance_m) continue;
      if (skip && std::binary_search(skip->begin(), skip->end(), v)) continue;
      // The node's own view once; each twin's once (ViewsDiffer's comparison, without observing the
      // node again for every mode).
      ViewOf(*models.sensor, graph.node(v), params.range_tolerance_m, &node_view);
      double w = 0.0;
      for (std::size_t j = 0; j < m; ++j) {
        if (j == i) continue;
        const Pose vj = TransportPose(mu, belief[j].g.mean, graph.node(v));
        if (!models.IsFree(vj)) continue;
        ViewOf(*models.sensor, vj, params.range_tolerance_m, &twin_view);
        if (Differ(node_view, twin_view, params.range_tolerance_m, params.bearing_tolerance_rad))
          w += belief[j].weight / total;
      }
      if (w > 0.0) scored.push_back({w, d2, v});
    }
    // Within Algorithm 4's neighbourhood first (the receding horizon disambiguates step by step;
    // a far target costs a long RRT* and long rollouts), then by the weight told apart, then closer.
    const double r2 = targets.neighbourhood_radius_m * targets.neighbourhood_radius_m;
    std::stable_sort(scored.begin(), scored.end(), [&](const Scored& a, const Scored& b) {
      const bool ia = a.d2 <= r2, ib = b.d2 <= r2;
      if (ia != ib) return ia;
      if (a.weight != b.weight) return a.weight > b.weight;
      return a.d2 < b.d2;
    });
    for (std::size_t k = 0; k < scored.size() && static_cast<int>(k) < count; ++k) ranked[i].push_back(scored[k].node);
  });
  return ranked;
}

bool Indistinguishable(const Gaussian& a, const Gaussian& b, const UniquenessGraph& graph, const Models& models,
                       const DistinguishParams& params) {
  const double sigma_p = std::sqrt(std::max({0.0, MaxPositionVariance(a.cov), MaxPositionVariance(b.cov)}));
  const double sigma_th = std::sqrt(std::max({0.0, a.cov(2, 2), b.cov(2, 2)}));
  int compared = 0;
  for (int dir = 0; dir < 2; ++dir) {
    const Pose& from = dir == 0 ? a.mean : b.mean;
    const Pose& to = dir == 0 ? b.mean : a.mean;
    // Only the places the robot could drive to from the mode tell anything.
    const std::vector<char> reachable = ReachableNodes(graph, models, from, params.reachability_cell_m);
    for (std::size_t v = 0; v < graph.size(); ++v) {
      if (!reachable[v]) continue;
      const Pose& node = graph.node(static_cast<int>(v));
      const Pose twin = TransportPose(from, to, node);
      const double rho = (Position(node) - Position(from)).norm();
      const double error_m = 3.0 * (sigma_p + rho * sigma_th);
      // A far node's twin is known only roughly; it is still compared, with the tolerances widened by
      // the error (so that estimation error alone never tells twins apart). Skipping it instead would
      // call modes indistinguishable on the evidence of the few nodes near them (the arcs of modes
      // around one landmark look alike nearby and differ farther away).
      if (error_m <= params.max_replay_error_m) ++compared;
      if (!models.map->IsDiskFree(Position(twin), std::max(0.0, models.robot_radius_m - error_m))) return false;
      if (ViewsDiffer(*models.sensor, node, twin, params, error_m, 3.0 * sigma_th + error_m)) return false;
    }
  }
  return compared > 0;
}

bool NoModeCanBeSingledOut(const GaussianMixture& belief, const UniquenessGraph& graph, const Models& models,
                           const DistinguishParams& params) {
  const std::size_t m = belief.size();
  if (m < 2) return false;
  for (std::size_t i = 0; i < m; ++i) {
    bool partner = false;
    for (std::size_t j = 0; j < m && !partner; ++j)
      if (j != i) partner = Indistinguishable(belief[i].g, belief[j].g, graph, models, params);
    if (!partner) return false;
  }
  return true;
}

const ParamDecls<DistinguishParams>& DistinguishParamDecls() {
  static const ParamDecls<DistinguishParams> decls = [] {
    ParamDecls<DistinguishParams> d;
    d.Real("range_tolerance_m", "m", 0, 100, "same-ID landmarks closer in range look alike ...",
           &DistinguishParams::range_tolerance_m);
    d.Real("bearing_tolerance_rad", "rad", 0, kPi, "... and in bearing", &DistinguishParams::bearing_tolerance_rad);
    d.Int("max_view_comparisons", "", 1, 1000000000,
          "view comparisons per target ranking (nodes ranked per mode shrink with the mode count)",
          &DistinguishParams::max_view_comparisons);
    d.Real("max_replay_error_m", "m", 0, 1e6,
           "indistinguishable test: some node within this replay error must have been compared",
           &DistinguishParams::max_replay_error_m).Probe("0");
    return d;
  }();
  return decls;
}

}  // namespace m3p
