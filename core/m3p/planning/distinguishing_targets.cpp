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

// The observations of `x` that are certain enough to compare: those not within the range tolerance
// of the range limit (a landmark there may or may not be seen from an estimated pose).
void ComparableView(const LandmarkSensor& sensor, const Pose& x, double range_tolerance_m,
                    std::vector<LandmarkObservation>* out) {
  sensor.Observe(x, out);
  const double limit = sensor.params().range_m - range_tolerance_m;
  out->erase(std::remove_if(out->begin(), out->end(), [&](const LandmarkObservation& o) { return o.range_m > limit; }),
             out->end());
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

}  // namespace

bool ViewsDiffer(const LandmarkSensor& sensor, const Pose& a, const Pose& b, const DistinguishParams& params,
                 double extra_m, double extra_rad) {
  // Each view's certain observations must be explained by the other view's observations (seen out to
  // the full range), and the other way round.
  const double range_tol = params.range_tolerance_m + extra_m;
  const double bearing_tol = params.bearing_tolerance_rad + extra_rad;
  thread_local std::vector<LandmarkObservation> ca, cb, fa, fb;
  ComparableView(sensor, a, range_tol, &ca);
  ComparableView(sensor, b, range_tol, &cb);
  sensor.Observe(a, &fa);
  sensor.Observe(b, &fb);
  return !Matches(ca, fb, range_tol, bearing_tol) || !Matches(cb, fa, range_tol, bearing_tol);
}

std::vector<std::vector<int>> RankDistinguishingTargets(const GaussianMixture& belief, const UniquenessGraph& graph,
                                                        const Models& models, const TargetSelectionParams& targets,
                                                        const DistinguishParams& params, int count,
                                                        const std::vector<std::vector<int>>* excluded) {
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
  std::vector<int> order(n);
  std::vector<Scored> scored;
  for (std::size_t i = 0; i < m; ++i) {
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
      double w = 0.0;
      for (std::size_t j = 0; j < m; ++j) {
        if (j == i) continue;
        const Pose vj = TransportPose(mu, belief[j].g.mean, graph.node(v));
        if (!models.IsFree(vj)) continue;
        if (ViewsDiffer(*models.sensor, graph.node(v), vj, params)) w += belief[j].weight / total;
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
  }
  return ranked;
}

bool Indistinguishable(const Gaussian& a, const Gaussian& b, const UniquenessGraph& graph, const Models& models,
                       const DistinguishParams& params) {
  const double sigma_p = std::sqrt(std::max({0.0, MaxPositionVariance(a.cov), MaxPositionVariance(b.cov)}));
  const double sigma_th = std::sqrt(std::max({0.0, a.cov(2, 2), b.cov(2, 2)}));
  for (int dir = 0; dir < 2; ++dir) {
    const Pose& from = dir == 0 ? a.mean : b.mean;
    const Pose& to = dir == 0 ? b.mean : a.mean;
    for (std::size_t v = 0; v < graph.size(); ++v) {
      const Pose& node = graph.node(static_cast<int>(v));
      const Pose twin = TransportPose(from, to, node);
      const double rho = (Position(node) - Position(from)).norm();
      const double error_m = 3.0 * (sigma_p + rho * sigma_th);
      if (!models.map->IsDiskFree(Position(twin), std::max(0.0, models.robot_radius_m - error_m))) return false;
      if (ViewsDiffer(*models.sensor, node, twin, params, error_m, 3.0 * sigma_th + error_m)) return false;
    }
  }
  return true;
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

}  // namespace m3p
