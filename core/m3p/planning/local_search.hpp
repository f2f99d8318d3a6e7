#pragma once
// The hypothesis-relative search of the greedy active-localization baselines (nearest_informative,
// entropy_greedy; planning/greedy_localization.hpp).
//
// Every hypothesis moves rigidly with the robot under the same controls (the unicycle's noise-free
// motion is body-frame), so a motion of the robot is one path in its own frame, and hypothesis i
// follows it from its mean mu_i. The search expands an 8-connected lattice of relative poses around
// the robot (cells of step_m; headings k pi / 4; a move is a turn in place to a neighbouring heading,
// free of distance, or a drive to the next cell along the heading: step_m, or step_m sqrt 2 on a
// diagonal) in order of path length (Dijkstra; turns break ties), and along every path it follows
// each hypothesis:
//   - its disk (robot radius + clearance) must stay free: a hypothesis whose disk would collide is
//     ruled out for the rest of the path; without a bumper that is a risk (the robot would collide if
//     it were the truth), and a path is kept only while the ruled-out weight is at most
//     max_collision_risk; with a bumper it is an outcome the robot would sense (no risk), and the path
//     ends there (the robot would stop at the contact and decide again);
//   - what it would see: at every cell reached, the IDs it is certain to see (LandmarkSensor::
//     PredictVisible with the filter's margins, as NBM3P's exploration reads them), folded into a
//     signature of the path, and with a bumper the step at which it bumps.
// Hypotheses with different signatures at a node are told apart by driving there. Deterministic,
// parallel over hypotheses through the executor; the work is bounded by max_evaluations (hypothesis x
// node evaluations): a belief of many hypotheses searches a smaller neighbourhood.

#include <cstdint>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct LocalSearchParams {
  double step_m = 0.5;                   ///< lattice cell
  /// Search no farther than this from the robot: the default covers the worlds m3p ships (the nearest
  /// informative place from six_corridor's paper pose is 15-30 m away, beyond the corridor's end).
  double radius_m = 50.0;
  /// Within this of the robot only the bare robot radius must be free (as RRT*'s escape radius): a
  /// hypothesis near a wall can still leave it.
  double escape_radius_m = 1.0;
  double clearance_m = 0.15;  ///< added to the robot radius when a hypothesis' path is checked (RRT*'s clearance)
  std::size_t max_evaluations = 2000000;  ///< hypothesis x node evaluations per search at most
};

/// The fields of LocalSearchParams as parameters (sim/params.cpp mounts them as "local_search.*").
const ParamDecls<LocalSearchParams>& LocalSearchParamDecls();

struct LocalNode {
  Pose rel = Pose::Zero();  ///< the robot's pose relative to where it is now
  double length_m = 0.0;    ///< path length to here
  int turns = 0;            ///< turns in place on the way
  int parent = -1;          ///< node index (-1: the root)
  double risk = 0.0;        ///< weight of the hypotheses that would have collided on the way (no bumper)
  /// Hypotheses told apart here: the distinct signatures of the hypotheses still in play (and, with a
  /// bumper, those that bumped), and the expected entropy of the belief's weights after the path,
  /// sum over signature groups g of W_g H(w | g) [nats].
  int groups = 1;
  double expected_entropy = 0.0;
};

struct LocalSearchResult {
  std::vector<LocalNode> nodes;  ///< in the order settled (nodes[0]: the root)
  double entropy_now = 0.0;      ///< H(w) of the belief's weights [nats]
  bool truncated = false;        ///< the evaluation budget ended the search before the radius did
  /// The labels of the hypotheses that collide (ruled out by a collision) on the way to node n.
  std::vector<int> CollidingLabels(const GaussianMixture& belief, int node) const;
  std::vector<std::vector<char>> collided;  ///< per node, per hypothesis
};

/// Expands the lattice (see the header comment). `bump_sensing`: the robot has a bumper.
LocalSearchResult SearchLocalPaths(const GaussianMixture& belief, const Models& models, const LocalSearchParams& params,
                                   const MeasurementUpdateParams& measurement, double max_collision_risk,
                                   bool bump_sensing, const Executor& ex);

/// The controls that drive the robot from the root to node n (turns in place, then drives), at the
/// motion model's limits.
std::vector<Control> LocalPathControls(const LocalSearchResult& search, int node, const UnicycleParams& motion);

}  // namespace m3p
