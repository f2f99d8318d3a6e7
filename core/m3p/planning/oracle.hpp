#pragma once
// The optimal bound of active localization (issue 21; profiles/ALGORITHMS.md, "The oracle"): the least
// travel after which every wrong hypothesis has been contradicted, for a robot that knows the truth.
//
// The hypotheses of a kidnapped unicycle move rigidly with the truth under the same controls: mode j is
// the truth composed with a fixed SE(2) transform T_j = mu_j (+) truth^-1, so when the true robot is at
// truth (+) r (r: a pose relative to where it starts), mode j is at mu_j (+) r. A wrong mode j is
// contradicted at r by evidence that the right mode (the belief's mode at the truth, moved the same way,
// to mu_right (+) r; it carries the belief's estimation error, which matters near a landmark, where a
// centimetre turns a bearing) explains and j does not:
//   - view: the truth's noise-free observation at truth (+) r, fitted to mode j moved to mu_j (+) r with
//     its covariance P_j by the belief's own update (UpdateWithObservations without changing the state:
//     association by ID within the gate, the visibility margins of P_j, S = H P_j H^T + R), leaves a
//     measurement unexplained: a landmark seen that j cannot explain (no same-ID prediction, or none
//     within the gate), or one j is certain to see missed. A view that j explains, however badly
//     (a large matched NIS), does not count: the EKF absorbs such an offset into j's mean, and m3p's
//     prune rule (gmm.prune_rule = unexplained) removes only modes that failed to explain a measurement;
//   - collision (rules.collisions_contradict: the free-space rule or the bumper's no-bump evidence):
//     j's disk, shrunk by its bump tolerance (OracleRules), is not free where the right mode's is;
//   - bump (rules.bump_sensing): the truth, driving one lattice move on, would bump (its disk would
//     enter an obstacle) where j's disk, grown by the tolerance, stays free along the move (and the right
//     mode's does not); the robot
//     stops at the contact, so this costs no travel.
// The rule is the belief's own, on noise-free data, at the mode's covariance when the oracle is asked
// (Algorithm 1's, for the bound): a view that leaves nothing unexplained does not make the belief drop
// the mode, so a planner needs at least this much evidence.
// The covariance is held fixed along the path (the belief's grows with odometry and shrinks with
// updates): the rule is consistent with the belief's, not identical to it, and the bound is the
// lattice's (see the test's tolerance, tests/oracle_test.cpp).
//
// The travel is measured on a lattice of cells of step_m about the truth's start position, a drive
// costing its length. With an omnidirectional sensor nothing depends on the heading: a cell is a state,
// the lattice is aligned with the world's axes and 16-connected (the 8 neighbours and the 8 knight's
// moves). With a limited field of view the heading is part of the state (8 headings, the lattice in
// the truth's frame as planning/local_search.hpp's), a turn in place costs nothing and a drive goes to
// the neighbour along the heading (8-connected). The truth's disk (the bare robot radius) must stay
// free, and the search stays within radius_m.
//   1. The bound: one Dijkstra from the start settles the lattice in order of travel and tests, at each
//      state, the modes not yet contradicted; d_j is the least travel to a state that contradicts j,
//      and max_j d_j bounds the tour below. It stops when every mode is contradicted, when the radius
//      is exhausted (a mode no reachable state contradicts: "indistinguishable", no finite bound), or
//      when max_evaluations (mode x state tests) is spent ("truncated": the travel reached then bounds
//      the modes still standing below, so the bound stays valid).
//   2. Exact (at most max_exact_modes wrong modes): the group Steiner path, an A* over (state, set of
//      contradicted modes as a bitmask) with the consistent heuristic max_{j not in set} (d_j - g(s)),
//      g the lattice distance from the start; within max_states settled states, else the bound.
// The result is a lattice distance: a continuous path can be shorter by the lattice's stretch (at most
// 1.0275 for the 16-connected lattice, 1.0824 for the 8-connected one) and by up to a cell at its ends
// (the contradicting region's boundary is sampled at the cells).
//
// Evaluation only: the recovery computes it from Algorithm 1's modes and the true pose after the belief
// is generated (sim/recovery.cpp); no planner reads it but the `oracle` planner
// (planning/oracle_planner.hpp), the bound's witness, which is told the truth. Pure and deterministic.

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct OracleParams {
  /// Compute the bound in every recovery (record: oracle_*, competitive_ratio*). The `oracle` planner
  /// computes its path whatever this says.
  bool enabled = true;
  double step_m = 0.25;      ///< lattice cell
  double radius_m = 60.0;    ///< search no farther than this from the start (the worlds m3p ships fit)
  int max_exact_modes = 12;  ///< exact group Steiner path up to this many wrong modes (bitmask A*)
  std::size_t max_states = 1000000;       ///< (lattice state x set) states the exact search settles at most
  std::size_t max_evaluations = 4000000;  ///< mode x lattice-state contradiction tests of the bound at most
};

/// The fields of OracleParams as parameters (sim/params.cpp mounts them as "oracle.*").
const ParamDecls<OracleParams>& OracleParamDecls();

/// What contradicts a mode, from the configuration (not parameters of the oracle's own).
struct OracleRules {
  MeasurementUpdateParams measurement;  ///< gmm.measurement: the belief's rules of association and charges
  bool bump_sensing = false;            ///< execution.bump_sensing: bumps are measurements
  bool collisions_contradict = true;    ///< a mode whose disk leaves free space is dropped (free-space rule)
  /// The tolerance of both rules, per mode as the belief's bump evidence sets it: bump_tolerance_sigmas
  /// standard deviations of its position (execution.bump_tolerance_sigmas), at least bump_tolerance_m
  /// (execution.bump_tolerance_min_m), at most 0.5 m.
  double bump_tolerance_sigmas = 3.0;
  double bump_tolerance_m = 0.05;
  /// The robot has just bumped here (DecisionState::last_step_bumped): a bump at the start is what it
  /// has already learnt, not new evidence.
  bool bumped_at_start = false;
};

/// One step of an oracle path, relative to the truth's pose where the path starts.
struct OracleWaypoint {
  Pose rel = Pose::Zero();  ///< where the truth drives to (heading: of the lattice state; omni: the drive's)
  /// Drive toward rel expecting a bump: the robot stops at the contact and stays where it was.
  bool bump = false;
};

struct OracleResult {
  /// "exact" (the group Steiner path), "bound" (max_j d_j: too many modes, or the exact search's budget),
  /// "truncated" (the bound's budget ended the search: the travel reached then, a lower bound),
  /// "indistinguishable" (some wrong mode no reachable state within the radius contradicts: no finite
  /// bound), "no_wrong_modes" (0).
  std::string status;
  bool exact = false;
  double distance_m = std::numeric_limits<double>::quiet_NaN();  ///< NaN for "indistinguishable"
  int wrong_modes = 0;
  /// Per wrong mode: d_j, the least travel to a state that contradicts it (infinity: none was reached).
  std::vector<double> mode_distance_m;
  /// exact: the group Steiner path; otherwise the path to the nearest state that contradicts some mode
  /// (not at the start). Empty when there is none.
  std::vector<OracleWaypoint> path;
  double path_length_m = 0.0;
  std::size_t lattice_states = 0;  ///< settled by the bound's Dijkstra
  std::size_t evaluations = 0;     ///< mode x state tests
  std::size_t exact_states = 0;    ///< settled by the exact search
};

/// The oracle for the truth at `truth` and the wrong modes (their means move; their covariances set the
/// margins and the innovation covariance of the view test; see the header comment). `right_mode`: the
/// belief's mode at the truth (null: none; a hypothesis at the truth stands in for it).
OracleResult ComputeOracle(const Models& models, const OracleParams& params, const OracleRules& rules,
                           const Pose& truth, const std::vector<Gaussian>& wrong_modes,
                           const Gaussian* right_mode);

/// The modes of `belief` that are wrong for the truth: not within (position_m, heading_rad) of it, as
/// the recovery's correctness tolerances judge a final estimate. *right: the index of the mode nearest
/// the truth among the others (-1: none is within the tolerances).
std::vector<int> WrongModes(const GaussianMixture& belief, const Pose& truth, double position_m, double heading_rad,
                            int* right = nullptr);

}  // namespace m3p
