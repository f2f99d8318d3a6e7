#pragma once
// FIRM, the Gaussian belief-space planner the paper uses before the kidnapping and after the
// recovery (Agha-mohammadi, Chakravorty, Amato, "FIRM: Sampling-based feedback motion planning
// under motion uncertainty and imperfect measurements", IJRR 2014).
//
// Offline: a roadmap of belief nodes. Each node is a pose with the stationary covariance of the EKF
// that watches the robot held at that pose by the node's stabilizer (the solution of the discrete
// algebraic Riccati equation of the EKF linearised at the node). Edges join nearby nodes whose
// nominal unicycle path (turn, drive, turn) is collision free; each edge carries a time-varying LQR
// that tracks the nominal trajectory, followed by the target node's stabilizer until the belief is in
// the node's funnel. Edge cost and success probability come from Monte Carlo simulation of that
// closed loop with noisy motion and sensing. Online: dynamic programming over the roadmap gives a
// feedback policy (node -> edge), and the same controllers execute it.
//
// Determinism: Monte Carlo run r of edge (i, j) draws from the stream (seed, kMonteCarlo, key, r) with
// key = i x 1,000,003 + j (independent of the edge's place in the list); edges are simulated in
// parallel through the Executor, each writing its own FirmEdge. Design: profiles/FIRM.md.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct FirmParams {
  int min_nodes = 80;                            ///< sampled nodes at least (start and goal come on top)
  int max_nodes = limits::kFirmMaxNodesDefault;  ///< mission: grow the roadmap up to this many nodes ...
  int node_batch = 10;                           ///< ... this many at a time, until start reaches goal
  double node_clearance_m = 0.15;                ///< extra clearance of sampled nodes beyond the robot radius
  double connection_radius_m = 6.0;              ///< connect nodes closer than this ...
  int max_neighbours = 10;                       ///< ... at most this many nearest ones per node
  double edge_clearance_m = 0.05;                ///< nominal edge paths keep this clearance beyond the radius
  int monte_carlo_runs = 10;                     ///< closed-loop simulations per edge
  double weight_information = 1.0;               ///< cost weight of the summed covariance trace
  double weight_distance = 0.01;                 ///< cost weight of the distance travelled [1/m]
  double weight_time = 0.001;                    ///< cost weight of the steps taken
  double failure_cost = 200.0;                   ///< cost-to-go of failure in dynamic programming
  // Controllers.
  double lqr_position_weight = 10.0;      ///< TV-LQR state cost on x, y
  double lqr_heading_weight = 1.0;        ///< TV-LQR state cost on theta
  double lqr_control_weight = 1.0;        ///< TV-LQR control cost
  double stabilizer_position_gain = 1.0;  ///< node stabilizer: speed per metre of error [1/s]
  double stabilizer_heading_gain = 1.5;   ///< node stabilizer: turn rate per radian of error [1/s]
  // Funnel: a belief has reached a node when its mean is within these bounds of the node and its
  // covariance trace is at most funnel_covariance_factor x the node's stationary trace (plus slack).
  double funnel_position_m = 0.1;
  double funnel_heading_rad = 0.1;
  double funnel_covariance_factor = 3.0;
  int stabilizer_step_limit = 300;  ///< steps allowed in the stabilizer before an edge fails
  double edge_step_factor = 2.0;    ///< edge step limit = factor x nominal steps + stabilizer limit
  /// What an edge whose belief is not in the target funnel by the edge step limit (a stabilizer
  /// timeout) means, in execution and in dynamic programming alike (SolveFirmPolicy):
  ///   kContinue: the policy goes on from the target node (its next edge starts there); DP prices a
  ///     timeout as arriving there (Q = cost + (p_success + p_timeout) J(to) + p_collision F);
  ///   kFail: the edge has failed and the mission ends ("edge_failed"); DP prices every failure as
  ///     the terminal failure cost (Q = cost + p_success J(to) + (1 - p_success) F).
  enum class TimeoutPolicy { kContinue, kFail };
  TimeoutPolicy stabilizer_timeout = TimeoutPolicy::kContinue;
  // Covariance (x I) of a node that cannot be localized [m^2, rad^2]: its funnel bound and where the Monte
  // Carlo of its edges starts. 1e-3 (3 cm, 1.8 deg) is of the order of 10 m of dead reckoning; a value
  // near 1 makes every edge out of such a node fail, and six_corridor's halls are mostly unobservable.
  double unobservable_variance = 1e-3;
  // State-additive process noise (std per step) of the robot held at a node, added to G Q(0) G^T in the
  // stationary covariance. At u = 0 the unicycle's noise moves the robot only along its heading, so
  // without it the lateral variance of the Riccati recursion decays to 0 (as 1/k, never converging); this
  // floor, like the authors' "wind" noise, makes the stationary covariance positive definite.
  double node_state_noise_m = 1e-4;
  double node_state_noise_rad = 1e-4;
  MeasurementUpdateParams measurement;  ///< the EKF's association and gating
};

/// The fields of FirmParams as parameters (sim/params.cpp mounts them as "firm.*").
const ParamDecls<FirmParams>& FirmParamDecls();

struct FirmNode {
  Pose pose = Pose::Zero();
  Mat3 stationary_cov = Mat3::Identity();  ///< stationary (posterior) EKF covariance at the node
  bool observable = true;                  ///< false: sees too few landmarks; large covariance
  int visible_landmarks = 0;
};

struct FirmEdge {
  int from = 0, to = 0;
  double cost = 0.0;            ///< expected cost from Monte Carlo (successful and failed runs)
  double success_prob = 0.0;    ///< fraction of runs that reached the target funnel
  double collision_prob = 0.0;  ///< fraction of runs that collided (the rest of the failures timed out)
  int runs = 0;
  double length_m = 0.0;  ///< nominal path length
  int nominal_steps = 0;
};

class FirmRoadmap {
 public:
  std::vector<FirmNode> nodes;
  std::vector<FirmEdge> edges;
  /// Outgoing edge indices per node (rebuilt by Index()).
  std::vector<std::vector<int>> out_edges;

  void Index();
  /// Edge index from `a` to `b`, -1 if none.
  int FindEdge(int a, int b) const;
};

/// A node for `pose`: its stationary covariance from the DARE of the EKF linearised there.
FirmNode MakeFirmNode(const Models& models, const Pose& pose, const FirmParams& params);

/// The stationary posterior covariance of the EKF of a robot held at `pose` (A = I, process noise
/// G Q(0) G^T plus the node state noise of `params`), by iterating the Riccati recursion to convergence.
/// Returns false (and leaves `cov` untouched) when the landmarks visible at `pose` do not make the pose
/// observable (the stacked measurement Jacobian has rank < 3).
bool StationaryCovariance(const Models& models, const Pose& pose, Mat3* cov, const FirmParams& params = FirmParams{});

/// Nominal controls of the edge a -> b (turn to b, drive, turn to b's heading).
std::vector<Control> EdgeNominalControls(const Models& models, const Pose& a, const Pose& b);

/// The directed edges (from, to) BuildFirmRoadmap would create over `node_poses`, without Monte
/// Carlo: each node's nearest neighbours within the connection radius whose nominal path is free.
/// Cheap (geometry only); lets a caller check connectivity before paying for the statistics.
std::vector<std::pair<int, int>> CandidateFirmEdges(const Models& models, const std::vector<Pose>& node_poses,
                                                    const FirmParams& params);

/// True when `to` can be reached from `from` along the directed `edges`.
bool Reachable(const std::vector<std::pair<int, int>>& edges, std::size_t nodes, int from, int to);

/// Builds the roadmap over `node_poses` (start and goal included by the caller): nodes, edges
/// (collision-free nominal paths to the nearest neighbours) and Monte Carlo edge statistics, in
/// parallel over edges.
FirmRoadmap BuildFirmRoadmap(const Models& models, const std::vector<Pose>& node_poses, const FirmParams& params,
                             std::uint64_t seed, const Executor& ex);

/// Adds a node for `belief` (mean and covariance as given) and edges from it to its neighbours (and
/// back), with Monte Carlo statistics; returns the new node's index. Used to join the localized
/// belief to the roadmap after a recovery.
int AddBeliefNode(FirmRoadmap* roadmap, const Models& models, const Gaussian& belief, const FirmParams& params,
                  std::uint64_t seed, const Executor& ex);

/// Adds `node` with edges to its neighbours and back (Monte Carlo for the new edges only); returns
/// its index. AddBeliefNode is this with a node made from a belief.
int AddFirmNode(FirmRoadmap* roadmap, const Models& models, const FirmNode& node, const FirmParams& params,
                std::uint64_t seed, const Executor& ex);

/// Monte Carlo statistics of one edge (runs with streams (seed, kMonteCarlo, edge_key, r)).
void EvaluateEdgeMonteCarlo(const Models& models, const FirmRoadmap& roadmap, const FirmParams& params,
                            std::uint64_t seed, std::uint64_t edge_key, FirmEdge* edge);

struct FirmPolicy {
  int goal = -1;
  std::vector<double> cost_to_go;  ///< per node
  std::vector<int> next_edge;      ///< per node: edge to take (-1 at the goal or when unreachable)
  int iterations = 0;
};

/// Value iteration: J(goal) = 0, J(i) = min over edges e = (i, j) of
///   cost_e + p_e J(j) + (1 - p_e) failure_cost                          (timeouts_continue false)
///   cost_e + (1 - c_e) J(j) + c_e failure_cost, c_e = collision_prob    (timeouts_continue true).
FirmPolicy SolveFirmPolicy(const FirmRoadmap& roadmap, int goal, double failure_cost, bool timeouts_continue = false);
/// The same, with failure_cost and the timeout rule of `params` (what execution does).
FirmPolicy SolveFirmPolicy(const FirmRoadmap& roadmap, int goal, const FirmParams& params);
/// Steps an edge may take (nominal part and stabilizer) before it counts as timed out:
/// ceil(edge_step_factor x nominal_steps) + stabilizer_step_limit (Monte Carlo and execution alike).
int EdgeStepLimit(int nominal_steps, const FirmParams& params);

/// The node path the policy takes from `start` (start ... goal), empty when the goal is unreachable.
std::vector<int> PolicyPath(const FirmRoadmap& roadmap, const FirmPolicy& policy, int start);

// ---- Controllers (used by the Monte Carlo simulation and by the mission) ----

/// Time-varying LQR tracking the nominal trajectory of an edge. Gains are computed once from the
/// linearisation along the nominal trajectory (backward Riccati recursion).
class EdgeController {
 public:
  EdgeController(const Models& models, const Pose& start, std::vector<Control> nominal, const FirmParams& params);
  std::size_t size() const { return nominal_.size(); }
  /// Control at step k (< size()) for the estimated pose: u_nom + K_k (x_nom - x_est), saturated.
  Control Compute(std::size_t k, const Pose& estimate) const;
  const std::vector<Pose>& nominal_trajectory() const { return trajectory_; }

 private:
  Models models_;  ///< a copy (Models is a cheap view), so a temporary Models may be passed
  std::vector<Control> nominal_;
  std::vector<Pose> trajectory_;
  std::vector<Eigen::Matrix<double, 2, 3>> gains_;
};

/// Pose regulator of a node: turn towards the node and drive while far, then turn to its heading.
class NodeStabilizer {
 public:
  NodeStabilizer(const Models& models, const FirmNode& node, const FirmParams& params);
  Control Compute(const Pose& estimate) const;
  /// Is the belief inside the node's funnel?
  bool InFunnel(const Gaussian& belief) const;

 private:
  Models models_;  ///< a copy, as in EdgeController
  FirmNode node_;
  FirmParams params_;
};

// ---- Files ----

struct Scenario;

/// What a roadmap file says about where it comes from.
struct RoadmapFileInfo {
  int version = 0;
  std::string scenario;              ///< the name of the scenario it was built for
  std::string geometry_fingerprint;  ///< ScenarioGeometryFingerprint of that scenario ("" in version 1 files)
};

/// The roadmap as m3p's JSON (format in profiles/FIRM.md), for `scenario`.
std::string FirmRoadmapToJson(const FirmRoadmap& roadmap, const Scenario& scenario);
/// Saves the roadmap with its edge statistics as JSON, atomically (WriteFileAtomically; `option` names
/// the output in errors).
void SaveFirmRoadmap(const FirmRoadmap& roadmap, const std::string& path, const Scenario& scenario,
                     const std::string& option = "--save-roadmap");
/// Loads a roadmap saved by SaveFirmRoadmap; throws InputError naming the file and field. Checks the
/// format, its sizes (limits::kMaxRoadmapNodes, kMaxRoadmapEdges), indices and values (finite poses,
/// symmetric positive semi-definite covariances, probabilities in [0, 1], costs >= 0), not the world.
FirmRoadmap LoadFirmRoadmap(const std::string& path, RoadmapFileInfo* info = nullptr);
/// The same from the file's text; `source` names it in errors.
FirmRoadmap ParseFirmRoadmapJson(const std::string& text, const std::string& source, RoadmapFileInfo* info = nullptr);
/// Imports the authors' saved roadmap (FIRMRoadMap_*.xml: <node id x y theta c11..c33/>,
/// <edge startVertexID endVertexID successProb cost/>), with the same value checks.
FirmRoadmap ImportAuthorsFirmRoadmap(const std::string& path);
FirmRoadmap ParseAuthorsFirmRoadmap(const std::string& text, const std::string& source);

/// Loads the roadmap file at `path` (the authors' XML when it ends in .xml, else m3p's JSON) for
/// `scenario`, refusing one that does not belong to it: an m3p file saved for another scenario name or
/// geometry fingerprint, or any node whose robot disk is outside the bounds or in collision (the error
/// names the node). The authors' files carry no scenario, so their nodes are what is checked.
FirmRoadmap LoadFirmRoadmapFor(const std::string& path, const Scenario& scenario);
/// The same from the file's text; `authors`: the authors' XML format.
FirmRoadmap ParseFirmRoadmapFor(const std::string& text, const std::string& source, bool authors,
                                const Scenario& scenario);

}  // namespace m3p
