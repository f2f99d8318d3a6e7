// FIRM roadmap construction: belief nodes (stationary EKF covariance from the Riccati recursion),
// candidate edges, and the Monte Carlo edge statistics of the closed loop (TV-LQR, then the target
// node's stabilizer). Contracts in firm.hpp, design and parameters in profiles/FIRM.md.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/trace.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

void FirmRoadmap::Index() {
  out_edges.assign(nodes.size(), {});
  const int n = static_cast<int>(nodes.size());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const FirmEdge& edge = edges[e];
    M3P_CHECK(edge.from >= 0 && edge.from < n && edge.to >= 0 && edge.to < n,
              "FIRM edge joins a node that does not exist");
    out_edges[edge.from].push_back(static_cast<int>(e));
  }
}

int FirmRoadmap::FindEdge(int a, int b) const {
  if (a < 0 || a >= static_cast<int>(out_edges.size())) return -1;
  for (int e : out_edges[a])
    if (edges[e].to == b) return e;
  return -1;
}

namespace {

constexpr int kMaxRiccatiIterations = 100000;
constexpr double kRiccatiTolerance = 1e-10;
/// Smallest eigenvalue of sum H^T H, relative to the largest, for the stacked H to count as rank 3.
constexpr double kRankTolerance = 1e-9;
/// Draws of the true initial pose before a Monte Carlo run gives up on finding a free one.
constexpr int kMaxInitialDraws = 100;

/// The information sum_i H_i^T R_i^-1 H_i of the landmarks visible at `pose`; returns whether the stacked
/// H has rank 3. `visible` receives the number of visible landmarks.
bool ObservationInformation(const Models& models, const Pose& pose, Mat3* information, int* visible) {
  thread_local std::vector<int> seen;
  models.sensor->VisibleLandmarks(pose, &seen);
  *visible = static_cast<int>(seen.size());
  Mat3 info = Mat3::Zero();
  Mat3 hth = Mat3::Zero();
  for (int i : seen) {
    const Vec2& l = models.sensor->landmarks()[i].position;
    const double distance = (l - Position(pose)).norm();
    if (distance < 1e-9) continue;  // the Jacobian is undefined on the landmark itself
    const Mat23 h = LandmarkSensor::Jacobian(pose, l);
    info += h.transpose() * models.sensor->NoiseCovariance(distance).inverse() * h;
    hth += h.transpose() * h;
  }
  *information = info;
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(hth, Eigen::EigenvaluesOnly);
  const double largest = eig.eigenvalues()[2];
  return largest > 0.0 && eig.eigenvalues()[0] > kRankTolerance * largest;
}

/// A matrix L with L L^T = cov: the Cholesky factor, or for a singular (positive semi-definite) cov the
/// symmetric square root with negative eigenvalues clamped to zero.
Mat3 CovarianceFactor(const Mat3& cov) {
  const Eigen::LLT<Mat3> llt(cov);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
}

/// Directed edge a -> b exists: the straight segment keeps the robot radius plus the edge clearance and
/// every pose of the nominal trajectory is free.
bool EdgeIsFree(const Models& models, const Pose& a, const Pose& b, const FirmParams& params) {
  if (!models.map->IsCapsuleFree(Position(a), Position(b), models.robot_radius_m + params.edge_clearance_m))
    return false;
  for (const Pose& x : NominalTrajectory(*models.motion, a, EdgeNominalControls(models, a, b)))
    if (!models.IsFree(x)) return false;
  return true;
}

/// Indices of the poses (other than `self`) within the connection radius of `p` whose segment to p is
/// free, nearest first (ties by index), at most max_neighbours of them.
std::vector<int> Neighbours(const Models& models, const std::vector<Pose>& poses, const Vec2& p, int self,
                            const FirmParams& params) {
  std::vector<std::pair<double, int>> near;
  for (std::size_t j = 0; j < poses.size(); ++j) {
    if (static_cast<int>(j) == self) continue;
    const double d = (Position(poses[j]) - p).norm();
    if (d <= params.connection_radius_m) near.emplace_back(d, static_cast<int>(j));
  }
  std::sort(near.begin(), near.end());
  std::vector<int> out;
  const double radius = models.robot_radius_m + params.edge_clearance_m;
  for (const auto& [d, j] : near) {
    if (static_cast<int>(out.size()) >= params.max_neighbours) break;
    if (models.map->IsCapsuleFree(p, Position(poses[j]), radius)) out.push_back(j);
  }
  return out;
}

std::vector<Pose> NodePoses(const std::vector<FirmNode>& nodes) {
  std::vector<Pose> poses;
  poses.reserve(nodes.size());
  for (const FirmNode& n : nodes) poses.push_back(n.pose);
  return poses;
}

FirmEdge Unevaluated(int from, int to) {
  FirmEdge e;
  e.from = from;
  e.to = to;
  return e;
}

std::uint64_t EdgeKey(int from, int to) {
  return static_cast<std::uint64_t>(from) * 1000003ull + static_cast<std::uint64_t>(to);
}

/// Runs Monte Carlo on edges [first, end) of the roadmap, in parallel, each writing its own edge.
void EvaluateEdges(const Models& models, FirmRoadmap* roadmap, std::size_t first, const FirmParams& params,
                   std::uint64_t seed, const Executor& ex) {
  const FirmRoadmap& rm = *roadmap;
  trace::Span span("firm.edges");
  span.Arg("edges", static_cast<long long>(roadmap->edges.size() - first));
  ex.ForEach(roadmap->edges.size() - first, 1, [&](std::size_t i) {
    FirmEdge& edge = roadmap->edges[first + i];
    EvaluateEdgeMonteCarlo(models, rm, params, seed, EdgeKey(edge.from, edge.to), &edge);
  });
}

}  // namespace

bool StationaryCovariance(const Models& models, const Pose& pose, Mat3* cov, const FirmParams& params) {
  Mat3 info;
  int visible = 0;
  if (!ObservationInformation(models, pose, &info, &visible)) return false;
  const Mat32 g = models.motion->NoiseJacobian(pose);
  const double sp = params.node_state_noise_m, sa = params.node_state_noise_rad;
  const Mat3 process = g * models.motion->NoiseCovariance(Control::Zero()) * g.transpose() +
                       Eigen::Vector3d(sp * sp, sp * sp, sa * sa).asDiagonal().toDenseMatrix();
  // Start from the posterior of one update of an uninformed prior (J^-1); every later posterior has more
  // information, so the iterates decrease monotonically to the stationary posterior.
  Mat3 p = info.inverse();
  for (int it = 0; it < kMaxRiccatiIterations; ++it) {
    Mat3 next = ((p + process).inverse() + info).inverse();
    Symmetrize(&next);
    const double change = (next - p).norm() / next.norm();
    p = next;
    if (change < kRiccatiTolerance) break;
  }
  *cov = p;
  return true;
}

FirmNode MakeFirmNode(const Models& models, const Pose& pose, const FirmParams& params) {
  FirmNode node;
  node.pose = Pose(pose[0], pose[1], WrapAngle(pose[2]));
  Mat3 info;
  ObservationInformation(models, node.pose, &info, &node.visible_landmarks);
  node.observable = StationaryCovariance(models, node.pose, &node.stationary_cov, params);
  if (!node.observable) node.stationary_cov = params.unobservable_variance * Mat3::Identity();
  return node;
}

std::vector<Control> EdgeNominalControls(const Models& models, const Pose& a, const Pose& b) {
  return ControlsFromPath(a, {b}, models.motion->params(), /*align_final_heading=*/true);
}

// Run r: the true initial pose is drawn from N(source pose, source covariance), truncated to free space
// (redrawn while it collides, at most kMaxInitialDraws times; a robot cannot stand inside an obstacle),
// the estimator starts at N(source pose, source covariance). Each step applies the TV-LQR (steps
// < nominal) or the target's stabilizer to the estimate, moves the true robot with sampled motion noise,
// fails on collision, senses with noise, and runs the EKF predict and update. The run succeeds when the
// estimate is in the target's funnel at or after the end of the nominal part, and fails at the step limit.
void EvaluateEdgeMonteCarlo(const Models& models, const FirmRoadmap& roadmap, const FirmParams& params,
                            std::uint64_t seed, std::uint64_t edge_key, FirmEdge* edge) {
  const FirmNode& source = roadmap.nodes.at(edge->from);
  const FirmNode& target = roadmap.nodes.at(edge->to);
  const UnicycleModel& motion = *models.motion;
  const EdgeController controller(models, source.pose, EdgeNominalControls(models, source.pose, target.pose), params);
  const NodeStabilizer stabilizer(models, target, params);
  const Mat3 factor = CovarianceFactor(source.stationary_cov);
  const int nominal_steps = static_cast<int>(controller.size());
  const int step_limit = EdgeStepLimit(nominal_steps, params);
  const int runs = std::max(0, params.monte_carlo_runs);

  std::vector<LandmarkObservation> z;
  double cost_sum = 0.0;
  int successes = 0, collisions = 0;
  for (int r = 0; r < runs; ++r) {
    Rng rng(seed, StreamPurpose::kMonteCarlo, {edge_key, static_cast<std::uint64_t>(r)});
    Pose truth = source.pose;
    bool free = false;
    for (int draw = 0; draw < kMaxInitialDraws && !free; ++draw) {
      Eigen::Vector3d n;
      for (int i = 0; i < 3; ++i) n[i] = rng.Normal();  // in order (argument evaluation order is unspecified)
      truth = source.pose + factor * n;
      truth[2] = WrapAngle(truth[2]);
      free = models.IsFree(truth);
    }
    Gaussian estimate{source.pose, source.stationary_cov};
    double information = 0.0, distance = 0.0;
    int steps = 0;
    bool success = false;
    for (int k = 0; free && k < step_limit; ++k) {
      const Control u = k < nominal_steps ? controller.Compute(static_cast<std::size_t>(k), estimate.mean)
                                          : stabilizer.Compute(estimate.mean);
      const Pose next = motion.Propagate(truth, u, motion.SampleNoise(u, rng));
      distance += (Position(next) - Position(truth)).norm();
      truth = next;
      ++steps;
      if (!models.IsFree(truth)) {
        ++collisions;
        break;
      }
      models.sensor->ObserveNoisy(truth, rng, &z);
      EkfPredict(motion, u, &estimate);
      UpdateWithObservations(*models.sensor, z, params.measurement, &estimate);
      information += estimate.cov.trace();
      if (k + 1 >= nominal_steps && stabilizer.InFunnel(estimate)) {
        success = true;
        break;
      }
    }
    cost_sum +=
        params.weight_information * information + params.weight_distance * distance + params.weight_time * steps;
    successes += success ? 1 : 0;
  }
  edge->runs = runs;
  edge->cost = runs > 0 ? cost_sum / runs : 0.0;
  edge->success_prob = runs > 0 ? static_cast<double>(successes) / runs : 0.0;
  edge->collision_prob = runs > 0 ? static_cast<double>(collisions) / runs : 0.0;
  edge->length_m = (Position(target.pose) - Position(source.pose)).norm();
  edge->nominal_steps = nominal_steps;
}

std::vector<std::pair<int, int>> CandidateFirmEdges(const Models& models, const std::vector<Pose>& node_poses,
                                                    const FirmParams& params) {
  // Undirected candidate pairs: the union of every node's neighbour list.
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < node_poses.size(); ++i) {
    const int self = static_cast<int>(i);
    for (int j : Neighbours(models, node_poses, Position(node_poses[i]), self, params))
      pairs.emplace_back(std::min(self, j), std::max(self, j));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  std::vector<std::pair<int, int>> edges;
  for (const auto& [a, b] : pairs) {
    if (EdgeIsFree(models, node_poses[a], node_poses[b], params)) edges.emplace_back(a, b);
    if (EdgeIsFree(models, node_poses[b], node_poses[a], params)) edges.emplace_back(b, a);
  }
  std::sort(edges.begin(), edges.end());
  return edges;
}

bool Reachable(const std::vector<std::pair<int, int>>& edges, std::size_t nodes, int from, int to) {
  std::vector<std::vector<int>> out(nodes);
  for (const auto& [a, b] : edges) out[a].push_back(b);
  std::vector<char> seen(nodes, 0);
  std::vector<int> stack{from};
  seen[from] = 1;
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    if (v == to) return true;
    for (int w : out[v])
      if (!seen[w]) {
        seen[w] = 1;
        stack.push_back(w);
      }
  }
  return false;
}

FirmRoadmap BuildFirmRoadmap(const Models& models, const std::vector<Pose>& node_poses, const FirmParams& params,
                             std::uint64_t seed, const Executor& ex) {
  FirmRoadmap rm;
  rm.nodes.resize(node_poses.size());
  ex.ForEach(node_poses.size(), 4, [&](std::size_t i) { rm.nodes[i] = MakeFirmNode(models, node_poses[i], params); });
  for (const auto& [a, b] : CandidateFirmEdges(models, node_poses, params)) rm.edges.push_back(Unevaluated(a, b));
  EvaluateEdges(models, &rm, 0, params, seed, ex);
  rm.Index();
  return rm;
}

int AddBeliefNode(FirmRoadmap* roadmap, const Models& models, const Gaussian& belief, const FirmParams& params,
                  std::uint64_t seed, const Executor& ex) {
  FirmNode node;
  node.pose = Pose(belief.mean[0], belief.mean[1], WrapAngle(belief.mean[2]));
  node.stationary_cov = belief.cov;
  Mat3 info;
  node.observable = ObservationInformation(models, node.pose, &info, &node.visible_landmarks);
  return AddFirmNode(roadmap, models, node, params, seed, ex);
}

int AddFirmNode(FirmRoadmap* roadmap, const Models& models, const FirmNode& node, const FirmParams& params,
                std::uint64_t seed, const Executor& ex) {
  const int self = static_cast<int>(roadmap->nodes.size());
  const std::vector<int> neighbours = Neighbours(models, NodePoses(roadmap->nodes), Position(node.pose), -1, params);
  roadmap->nodes.push_back(node);
  const std::size_t first = roadmap->edges.size();
  for (int j : neighbours) {
    const Pose& other = roadmap->nodes[j].pose;
    if (EdgeIsFree(models, node.pose, other, params)) roadmap->edges.push_back(Unevaluated(self, j));
    if (EdgeIsFree(models, other, node.pose, params)) roadmap->edges.push_back(Unevaluated(j, self));
  }
  EvaluateEdges(models, roadmap, first, params, seed, ex);
  roadmap->Index();
  return self;
}

const ParamDecls<FirmParams>& FirmParamDecls() {
  static const ParamDecls<FirmParams> decls = [] {
    ParamDecls<FirmParams> d;
    // --- FIRM (the full mission) ---
    d.Int("min_nodes", "nodes", 1, 100000, "sampled roadmap nodes at least", &FirmParams::min_nodes);
    // Bounded so that any roadmap a mission builds fits a roadmap file (limits.hpp).
    d.Int("max_nodes", "nodes", 1, 5000, "grow the roadmap up to this many nodes ...", &FirmParams::max_nodes).Probe("90");
    d.Int("node_batch", "nodes", 1, 100000, "... this many at a time", &FirmParams::node_batch);
    d.Real("connection_radius_m", "m", 0, 1e6, "connect nodes closer than this ...", &FirmParams::connection_radius_m);
    d.Int("max_neighbours", "", 1, 100, "... at most this many nearest ones per node", &FirmParams::max_neighbours);
    d.Int("monte_carlo_runs", "", 1, 100000, "closed-loop simulations per edge", &FirmParams::monte_carlo_runs).Probe("1");
    d.Real("failure_cost", "", 0, 1e300, "cost-to-go of failure in dynamic programming", &FirmParams::failure_cost).Probe("0");
    d.Int("stabilizer_step_limit", "steps", 0, 1000000, "steps allowed in a node stabilizer",
          &FirmParams::stabilizer_step_limit).Probe("1");
    d.Enum<FirmParams::TimeoutPolicy>(
        "stabilizer_timeout",
        {{"continue", FirmParams::TimeoutPolicy::kContinue}, {"fail", FirmParams::TimeoutPolicy::kFail}},
        "an edge whose belief misses the funnel by its step limit: the policy goes on from the node (and DP prices "
        "it so), or the mission ends edge_failed (DP's terminal failure)",
        &FirmParams::stabilizer_timeout);
    return d;
  }();
  return decls;
}

}  // namespace m3p
