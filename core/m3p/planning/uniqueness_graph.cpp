#include "m3p/planning/uniqueness_graph.hpp"

#include <algorithm>
#include <limits>

namespace m3p {

UniquenessGraph::UniquenessGraph(std::vector<Pose> nodes, const LandmarkSensor& sensor, UniquenessGraphParams params)
    : nodes_(std::move(nodes)) {
  const std::size_t n = nodes_.size();
  visible_.resize(n);
  for (std::size_t i = 0; i < n; ++i) sensor.VisibleLandmarks(nodes_[i], &visible_[i]);
  edges_.resize(n);
  const double sep2 = params.min_separation_m * params.min_separation_m;
  for (std::size_t a = 0; a < n; ++a) {
    if (visible_[a].empty()) continue;
    for (std::size_t b = a + 1; b < n; ++b) {
      if (visible_[b].empty()) continue;
      if ((nodes_[a].head<2>() - nodes_[b].head<2>()).squaredNorm() <= sep2) continue;
      const int w = SharedIds(visible_[a], visible_[b], sensor.landmarks());
      if (w <= 0) continue;
      edges_[a].push_back({static_cast<int>(b), w});
      edges_[b].push_back({static_cast<int>(a), w});
    }
  }
  for (auto& e : edges_) std::sort(e.begin(), e.end(), [](const Edge& x, const Edge& y) { return x.to < y.to; });
}

int UniquenessGraph::SharedIds(const std::vector<int>& a, const std::vector<int>& b,
                               const std::vector<Landmark>& landmarks) {
  // Landmarks seen by only one of the two nodes, as sorted ID lists; the multiset intersection of
  // the two lists is the look-alike count.
  thread_local std::vector<int> ida, idb;
  ida.clear();
  idb.clear();
  std::size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    if (j == b.size() || (i < a.size() && a[i] < b[j])) {
      ida.push_back(landmarks[a[i++]].id);
    } else if (i == a.size() || b[j] < a[i]) {
      idb.push_back(landmarks[b[j++]].id);
    } else {  // same physical landmark
      ++i;
      ++j;
    }
  }
  std::sort(ida.begin(), ida.end());
  std::sort(idb.begin(), idb.end());
  int shared = 0;
  i = j = 0;
  while (i < ida.size() && j < idb.size()) {
    if (ida[i] < idb[j]) {
      ++i;
    } else if (idb[j] < ida[i]) {
      ++j;
    } else {
      ++shared;
      ++i;
      ++j;
    }
  }
  return shared;
}

std::size_t UniquenessGraph::num_edges() const {
  std::size_t m = 0;
  for (const auto& e : edges_) m += e.size();
  return m / 2;
}

int UniquenessGraph::EdgeWeight(int a, int b) const {
  const auto& e = edges_[a];
  auto it = std::lower_bound(e.begin(), e.end(), b, [](const Edge& x, int v) { return x.to < v; });
  return (it != e.end() && it->to == b) ? it->weight : 0;
}

std::vector<int> UniquenessGraph::NodesWithin(const Vec2& p, double radius) const {
  std::vector<int> out;
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if ((nodes_[i].head<2>() - p).squaredNorm() <= r2) out.push_back(static_cast<int>(i));
  return out;
}

std::vector<std::vector<int>> RankTargetNodes(const std::vector<Pose>& mode_means, const UniquenessGraph& graph,
                                              const TargetSelectionParams& params, int count,
                                              const std::vector<std::vector<int>>* excluded) {
  const std::size_t m = mode_means.size();
  const std::size_t n = graph.size();
  // Neighbourhood membership: in[l][p] = node p is in N_l.
  std::vector<std::vector<int>> hood(m);
  std::vector<std::vector<char>> in(m, std::vector<char>(n, 0));
  for (std::size_t l = 0; l < m; ++l) {
    hood[l] = graph.NodesWithin(mode_means[l].head<2>(), params.neighbourhood_radius_m);
    for (int p : hood[l]) in[l][p] = 1;
  }
  // The weight of v's edges into the other modes' neighbourhoods, sum_{j != i} sum_{e in E(v)}
  // [e.to in N_j] w_e, is sum_e w_e (count(e.to) - [e.to in N_i]) with count(p) the number of
  // neighbourhoods holding p: one pass over the edges per node and one per (mode, node) instead of
  // one per (mode, node, other mode). Integer sums, so the same numbers as the nested loops.
  std::vector<int> count_in(n, 0);
  for (std::size_t l = 0; l < m; ++l)
    for (int p : hood[l]) ++count_in[p];
  std::vector<long> into_all(n, 0);
  for (std::size_t v = 0; v < n; ++v)
    for (const UniquenessGraph::Edge& e : graph.edges(static_cast<int>(v)))
      into_all[v] += static_cast<long>(e.weight) * count_in[e.to];
  struct Scored {
    long w;
    int seen;
    double d2;
    int node;
  };
  std::vector<std::vector<int>> ranked(m);
  std::vector<Scored> scored;
  for (std::size_t i = 0; i < m; ++i) {
    scored.clear();
    const Vec2 mu = mode_means[i].head<2>();
    const std::vector<int>* skip = (excluded && i < excluded->size()) ? &(*excluded)[i] : nullptr;
    for (int v : hood[i]) {
      const int seen = static_cast<int>(graph.visible(v).size());
      if (seen < params.min_visible_landmarks) continue;
      const double d2 = (graph.node(v).head<2>() - mu).squaredNorm();
      if (d2 < params.min_target_distance_m * params.min_target_distance_m) continue;
      if (skip && std::binary_search(skip->begin(), skip->end(), v)) continue;
      long w = into_all[v];
      for (const UniquenessGraph::Edge& e : graph.edges(v))
        if (in[i][e.to]) w -= e.weight;
      scored.push_back({w, seen, d2, v});
    }
    // Lightest first; ties: more landmarks seen, then closer, then the lower index (nodes are visited
    // in ascending order, so a stable sort keeps that last rule).
    std::stable_sort(scored.begin(), scored.end(), [](const Scored& a, const Scored& b) {
      if (a.w != b.w) return a.w < b.w;
      if (a.seen != b.seen) return a.seen > b.seen;
      return a.d2 < b.d2;
    });
    for (std::size_t k = 0; k < scored.size() && static_cast<int>(k) < count; ++k) ranked[i].push_back(scored[k].node);
  }
  return ranked;
}

std::vector<int> SelectTargetNodes(const std::vector<Pose>& mode_means, const UniquenessGraph& graph,
                                   const TargetSelectionParams& params) {
  const std::vector<std::vector<int>> ranked = RankTargetNodes(mode_means, graph, params, 1);
  std::vector<int> targets(ranked.size(), -1);
  for (std::size_t i = 0; i < ranked.size(); ++i)
    if (!ranked[i].empty()) targets[i] = ranked[i][0];
  return targets;
}

const ParamDecls<UniquenessGraphParams>& UniquenessGraphParamDecls() {
  static const ParamDecls<UniquenessGraphParams> decls = [] {
    ParamDecls<UniquenessGraphParams> d;
    d.Real("min_separation_m", "m", 0, 1e6,
           "join only uniqueness-graph nodes farther apart than this (authors: 2 x range)",
           &UniquenessGraphParams::min_separation_m).Probe("20");
    return d;
  }();
  return decls;
}

const ParamDecls<TargetSelectionParams>& TargetSelectionParamDecls() {
  static const ParamDecls<TargetSelectionParams> decls = [] {
    ParamDecls<TargetSelectionParams> d;
    d.Real("neighbourhood_radius_m", "m", 0, 1e6, "R of Algorithm 4", &TargetSelectionParams::neighbourhood_radius_m).Probe("5");
    d.Real("min_target_distance_m", "m", 0, 1e6, "targets closer to the mode than this are skipped",
           &TargetSelectionParams::min_target_distance_m);
    d.Int("min_visible_landmarks", "landmarks", 0, 1000, "targets must see at least this many",
          &TargetSelectionParams::min_visible_landmarks);
    return d;
  }();
  return decls;
}

}  // namespace m3p
