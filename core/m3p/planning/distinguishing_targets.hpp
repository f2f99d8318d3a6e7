#pragma once
// Distinguishing targets: a variant of Algorithm 4 that tests disambiguation directly, and the test
// of whether two modes can ever be told apart.
//
// Algorithm 4 scores a node by the weight of its uniqueness-graph edges into the other modes'
// neighbourhoods. Those edges join *sampled* nodes, so a node without edges is not necessarily
// unique: its look-alike place may simply hold no sampled node (this is how, at the paper's pose,
// seed 22, both modes of a twin pair get targets that tell nothing apart and NBM3P shuttles between
// them). Here the question is asked of the geometry itself. If the robot is at mode i and drives to
// node v, then had it been at mode j it would have made the same body-frame motion and arrived at
//     v_j = mu_j (+) (mu_i (-) v)      (SE(2) composition: v seen from mu_i, replayed from mu_j).
// v distinguishes j from i when v_j is free and what the robot sees at v and at v_j differs: another
// ID multiset, or a landmark of the same ID at a range or bearing that differs by more than the
// tolerances (landmarks within the range tolerance of the range limit are compared leniently: an
// estimated pose may or may not see them). (When v_j is not free, mode j could not make the motion; that is information
// too, but only at the risk of a collision, which the rollouts price; it does not count here.)
//
// RankDistinguishingTargets scores each eligible node v (seeing >= min_visible_landmarks, at least
// min_target_distance_m from mu_i, among the nodes nearest to mu_i that max_view_comparisons allows) with the
// weight of the modes it distinguishes from i; best first: nodes within Algorithm 4's neighbourhood
// radius before the others, then the larger weight, then the closer node, then the lower index. Nodes
// that distinguish nothing are not returned.
//
// Indistinguishable(i, j): no node of the graph that the robot could drive to from the mode
// distinguishes them, and none makes one of them collide where the other is free: the roadmap holds
// no place where the robot could tell them apart,
// so if the truth is one of the two the belief never becomes unimodal (a symmetry of the world, like
// two identical rooms without a unique landmark). The recovery uses it to end early with
// "unsolvable".
//
// Pure and deterministic; the sensor's exact visibility (noise-free, no margins).

#include <vector>

#include "m3p/common/executor.hpp"
#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"
#include "m3p/planning/uniqueness_graph.hpp"

namespace m3p {

struct DistinguishParams {
  double range_tolerance_m = 0.3;       ///< same-ID landmarks closer in range than this look alike ...
  double bearing_tolerance_rad = 0.25;  ///< ... and in bearing
  /// Rank, for each mode, the nodes nearest to it, as many as keep the view comparisons of one ranking
  /// (modes x nodes x (modes - 1)) within this budget (all nodes for a few modes).
  int max_view_comparisons = 30000;
  /// Indistinguishable(): every reachable node is compared, with the tolerances widened by its replay
  /// error 3 (sigma_p + rho sigma_theta); a pair is called indistinguishable only if at least one node
  /// within this replay error was compared (near nodes are the evidence; far ones can only refute).
  double max_replay_error_m = 0.5;
  /// Indistinguishable(): only nodes the robot can drive to from the mode count (a breadth-first search
  /// over cells of this size whose centres keep the robot disk free).
  double reachability_cell_m = 0.25;
};

/// The fields of DistinguishParams as parameters (sim/params.cpp mounts them as "distinguish.*").
const ParamDecls<DistinguishParams>& DistinguishParamDecls();

/// v_j = to (+) (from (-) v): pose v, seen from `from`, replayed from `to`.
Pose TransportPose(const Pose& from, const Pose& to, const Pose& v);

/// True when the noise-free observations at a and b look different (see the header comment), with the
/// tolerances of `params` widened by `extra_m` (range) and `extra_rad` (bearing).
bool ViewsDiffer(const LandmarkSensor& sensor, const Pose& a, const Pose& b, const DistinguishParams& params,
                 double extra_m = 0.0, double extra_rad = 0.0);

/// For every mode, up to `count` nodes that distinguish it from the other modes, best first, skipping
/// excluded[i] (sorted; may be null). The modes are ranked independently, in parallel through `ex`
/// (each writes its own row: the same result at any thread count).
std::vector<std::vector<int>> RankDistinguishingTargets(const GaussianMixture& belief, const UniquenessGraph& graph,
                                                        const Models& models, const TargetSelectionParams& targets,
                                                        const DistinguishParams& params, int count,
                                                        const std::vector<std::vector<int>>* excluded = nullptr,
                                                        const Executor& ex = Serial());

/// No node of the graph tells modes a and b apart (see the header comment). The modes are estimates, so
/// a node at distance rho is replayed with an error of up to 3 (sigma_p + rho sigma_theta) (the larger of
/// the two modes' position and heading standard deviations); the tolerances and the free-space test
/// allow for it, so that an exact twin is not told apart by estimation error alone. Some node within
/// max_replay_error_m must have been compared.
bool Indistinguishable(const Gaussian& a, const Gaussian& b, const UniquenessGraph& graph, const Models& models,
                       const DistinguishParams& params);

/// True when every mode has an indistinguishable partner among the others: whichever mode is the
/// truth, the belief can never become unimodal.
bool NoModeCanBeSingledOut(const GaussianMixture& belief, const UniquenessGraph& graph, const Models& models,
                           const DistinguishParams& params);

}  // namespace m3p
