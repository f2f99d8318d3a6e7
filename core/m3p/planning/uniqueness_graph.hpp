#pragma once
// The uniqueness graph G_u of NBM3P (section III-C-1) and Algorithm 4 (target node per mode).
//
// Each node's observation is computed once: the landmarks visible from its pose (exact
// visibility). Two nodes are joined when they would see look-alike information; the weight is the
// number of IDs they share, counted as a multiset. We do not count an ID as shared when both nodes
// see the *same physical* landmark: seeing the same landmark from two places is no ambiguity. This
// subsumes the authors' rule of joining only nodes more than twice the sensor range apart (two such
// nodes cannot see a common landmark); that rule is available as `min_separation_m`.
//
// Algorithm 4: for mode i, N_i = nodes within `neighbourhood_radius_m` of mu_i. Each v in N_i is
// scored with the total weight of its edges into the neighbourhoods N_j of all other modes j != i
// (an edge into several neighbourhoods counts once per neighbourhood, as in the paper's loops), and
// the lightest v is the target. Choices where the paper is silent: a node that sees no landmark is
// not eligible (it has no edges, so it would always win, yet it disambiguates nothing), nor is one
// closer than `min_target_distance_m` to mu_i (the mode is already there). Ties go to the node that
// sees more landmarks, then to the one closer to mu_i, then to the lower index.

#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/common/types.hpp"
#include "m3p/models/landmark_sensor.hpp"

namespace m3p {

struct UniquenessGraphParams {
  double min_separation_m = 0.0;  ///< join only nodes farther apart than this (authors: 2 x range)
};

/// The fields of UniquenessGraphParams as parameters (sim/params.cpp mounts them as "uniqueness.*").
const ParamDecls<UniquenessGraphParams>& UniquenessGraphParamDecls();

class UniquenessGraph {
 public:
  struct Edge {
    int to = 0;
    int weight = 0;
  };

  UniquenessGraph(std::vector<Pose> nodes, const LandmarkSensor& sensor, UniquenessGraphParams params = {});

  std::size_t size() const { return nodes_.size(); }
  const std::vector<Pose>& nodes() const { return nodes_; }
  const Pose& node(int i) const { return nodes_[i]; }
  /// Landmark indices visible from node i, ascending.
  const std::vector<int>& visible(int i) const { return visible_[i]; }
  const std::vector<Edge>& edges(int i) const { return edges_[i]; }
  std::size_t num_edges() const;
  /// Weight of the edge a-b (0 if none).
  int EdgeWeight(int a, int b) const;
  /// Look-alike count of two nodes' observations (the edge weight before the separation rule).
  static int SharedIds(const std::vector<int>& a, const std::vector<int>& b, const std::vector<Landmark>& landmarks);

  /// Nodes within `radius` of p, ascending.
  std::vector<int> NodesWithin(const Vec2& p, double radius) const;

 private:
  std::vector<Pose> nodes_;
  std::vector<std::vector<int>> visible_;
  std::vector<std::vector<Edge>> edges_;
};

struct TargetSelectionParams {
  double neighbourhood_radius_m = 20.0;  ///< R of Algorithm 4 (the authors' value)
  double min_target_distance_m = 1.0;    ///< targets closer to the mode than this are skipped
  int min_visible_landmarks = 1;         ///< targets must see at least this many landmarks
};

/// The fields of TargetSelectionParams as parameters (sim/params.cpp mounts them as "targets.*").
const ParamDecls<TargetSelectionParams>& TargetSelectionParamDecls();

/// Algorithm 4 for every mode at once (the neighbourhoods are shared). Returns one node index per
/// mean (-1 where the neighbourhood holds no eligible node).
std::vector<int> SelectTargetNodes(const std::vector<Pose>& mode_means, const UniquenessGraph& graph,
                                   const TargetSelectionParams& params);

/// Algorithm 4's ranking: for every mode, up to `count` eligible nodes of its neighbourhood, best
/// first (the order above), skipping the nodes in excluded[i] (sorted; `excluded` may be null or
/// shorter than the means). RankTargetNodes(..., 1, nullptr)[i] is SelectTargetNodes(...)[i].
std::vector<std::vector<int>> RankTargetNodes(const std::vector<Pose>& mode_means, const UniquenessGraph& graph,
                                              const TargetSelectionParams& params, int count,
                                              const std::vector<std::vector<int>>* excluded = nullptr);

}  // namespace m3p
