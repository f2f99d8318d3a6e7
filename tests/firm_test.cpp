// FIRM (core/m3p/firm): stationary covariances, the controllers and their funnel, dynamic programming,
// roadmap files (m3p JSON and the authors' XML), determinism of the Monte Carlo edge statistics across
// executors, and a roadmap on the paper's six_corridor world that connects start to goal.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/planning/controls.hpp"
#include "m3p/planning/roadmap_nodes.hpp"
#include "m3p/scenario/scenario.hpp"

namespace {

using namespace m3p;

// The six_corridor world built as RecoveryWorld builds it (collision map, unicycle, landmark sensor).
struct SixCorridorWorld {
  Scenario scenario = LoadScenario("six_corridor");
  CollisionMap map{scenario.world, CollisionMap::Options{0.5, 1.5}};
  UnicycleModel motion{scenario.motion};
  LandmarkSensor sensor{scenario.landmarks, scenario.sensor, map, MeasurementUpdateParams{}.margin_max_m};
  Models models() const { return Models{&map, &motion, &sensor, scenario.robot_radius_m}; }
};

const SixCorridorWorld& World() {
  static const SixCorridorWorld world;
  return world;
}

std::vector<Pose> SampledPoses(int count, std::uint64_t seed, const FirmParams& params) {
  RoadmapNodeParams np;
  np.count = count;
  np.clearance_m = params.node_clearance_m;
  return SampleRoadmapNodes(World().map, World().scenario.robot_radius_m, np, seed);
}

/// Information sum H^T R^-1 H of the landmarks visible at x, computed here from the sensor's primitives.
Mat3 Information(const Pose& x) {
  std::vector<int> visible;
  World().sensor.VisibleLandmarks(x, &visible);
  Mat3 info = Mat3::Zero();
  for (int i : visible) {
    const Vec2& l = World().sensor.landmarks()[i].position;
    const Mat23 h = LandmarkSensor::Jacobian(x, l);
    info += h.transpose() * World().sensor.NoiseCovariance((l - Position(x)).norm()).inverse() * h;
  }
  return info;
}

int VisibleCount(const Pose& x) {
  std::vector<int> visible;
  World().sensor.VisibleLandmarks(x, &visible);
  return static_cast<int>(visible.size());
}

// ---- Stationary covariance (the DARE of the EKF at a node) ----

TEST(FirmStationaryCovariance, IsASymmetricPositiveDefiniteFixedPointOfTheRiccatiRecursion) {
  const Models models = World().models();
  const FirmParams params;
  std::vector<Pose> poses = {*World().scenario.start, *World().scenario.goal};
  for (const Pose& p : SampledPoses(40, 3, FirmParams{}))
    if (VisibleCount(p) >= 3) poses.push_back(p);
  ASSERT_GE(poses.size(), 6u);
  for (const Pose& x : poses) {
    Mat3 p;
    ASSERT_TRUE(StationaryCovariance(models, x, &p, params)) << x.transpose();
    EXPECT_EQ(p, p.transpose());
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(p);
    EXPECT_GT(eig.eigenvalues()[0], 0.0) << x.transpose();
    // One more Riccati step (prior P + G Q(0) G^T + the node state noise, posterior with every visible
    // landmark) leaves P.
    const Mat32 g = World().motion.NoiseJacobian(x);
    const Mat3 floor = Eigen::Vector3d(params.node_state_noise_m * params.node_state_noise_m,
                                       params.node_state_noise_m * params.node_state_noise_m,
                                       params.node_state_noise_rad * params.node_state_noise_rad)
                           .asDiagonal();
    const Mat3 w = g * World().motion.NoiseCovariance(Control::Zero()) * g.transpose() + floor;
    const Mat3 next = ((p + w).inverse() + Information(x)).inverse();
    EXPECT_LT((next - p).norm(), 1e-8 * p.norm()) << x.transpose();
    // Independent check with the library's EKF: the robot held at x (u = 0, the state noise added after
    // each prediction) observing its noise-free measurements converges to the same covariance.
    Gaussian ekf{x, 0.01 * Mat3::Identity()};
    std::vector<LandmarkObservation> z;
    World().sensor.Observe(x, &z);
    std::vector<int> visible;
    World().sensor.VisibleLandmarks(x, &visible);
    ASSERT_EQ(z.size(), visible.size());
    for (int step = 0; step < 20000; ++step) {
      EkfPredict(World().motion, Control::Zero(), &ekf);
      ekf.cov += floor;
      for (std::size_t i = 0; i < z.size(); ++i)
        EkfUpdateLandmark(World().sensor, World().sensor.landmarks()[visible[i]].position,
                          Vec2(z[i].range_m, z[i].bearing_rad), &ekf);
    }
    EXPECT_LT((ekf.cov - p).norm(), 1e-6 * p.norm()) << x.transpose();
  }
}

TEST(FirmStationaryCovariance, PosesSeeingFewerThanTwoLandmarksAreUnobservable) {
  const Models models = World().models();
  const FirmParams params;
  const Pose one(18.5, 29.0, 0.3);   // top hall: only landmark 22 at (18.5, 28.5) in range
  const Pose none(25.5, 29.0, 0.0);  // top hall between landmarks 21 and 41-43
  ASSERT_EQ(VisibleCount(one), 1);
  ASSERT_EQ(VisibleCount(none), 0);
  for (const Pose& x : {one, none}) {
    Mat3 p = 7.0 * Mat3::Identity();
    EXPECT_FALSE(StationaryCovariance(models, x, &p));
    EXPECT_EQ(p, 7.0 * Mat3::Identity()) << "left untouched";
    const FirmNode node = MakeFirmNode(models, x, params);
    EXPECT_FALSE(node.observable);
    EXPECT_EQ(node.stationary_cov, params.unobservable_variance * Mat3::Identity());
    EXPECT_EQ(node.visible_landmarks, VisibleCount(x));
  }
  const FirmNode goal = MakeFirmNode(models, *World().scenario.goal, params);
  EXPECT_TRUE(goal.observable);
  EXPECT_GE(goal.visible_landmarks, 2);
}

// ---- Controllers ----

// Without noise and with the estimate equal to the truth, the TV-LQR reproduces the nominal controls and
// ends exactly on the target; from an offset start it brings the error down.
TEST(FirmControllers, EdgeControllerTracksTheNominalTrajectory) {
  const Models models = World().models();
  const FirmParams params;
  const Pose a(14.0, 36.0, 0.0), b(14.5, 31.5, -1.2);
  const std::vector<Control> nominal = EdgeNominalControls(models, a, b);
  const EdgeController c(models, a, nominal, params);
  ASSERT_EQ(c.size(), nominal.size());
  ASSERT_EQ(c.nominal_trajectory().size(), nominal.size() + 1);
  Pose x = a;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Control u = c.Compute(k, x);
    EXPECT_LT((u - nominal[k]).norm(), 1e-12);
    x = World().motion.Propagate(x, u);
  }
  EXPECT_LT((Position(x) - Position(b)).norm(), 1e-9);
  EXPECT_LT(std::abs(WrapAngle(x[2] - b[2])), 1e-9);

  x = a + Pose(0.1, -0.1, 0.1);
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Control u = c.Compute(k, x);
    EXPECT_TRUE(World().motion.WithinLimits(u));
    x = World().motion.Propagate(x, u);
  }
  EXPECT_LT((Position(x) - Position(b)).norm(), 0.05);
  EXPECT_LT(std::abs(WrapAngle(x[2] - b[2])), 0.05);
}

// The stabilizer drives a belief 0.3 m / 0.2 rad off its node into the node's funnel within the step
// limit, in the noisy closed loop (true robot with motion and sensor noise, EKF on the estimate).
TEST(FirmControllers, StabilizerDrivesAPerturbedBeliefIntoTheFunnel) {
  const Models models = World().models();
  const FirmParams params;
  std::vector<FirmNode> nodes;
  for (const Pose& p : SampledPoses(60, 5, params)) {
    const FirmNode n = MakeFirmNode(models, p, params);
    if (n.observable && n.visible_landmarks >= 3 && World().map.Clearance(Position(p)) >= 0.9) nodes.push_back(n);
    if (nodes.size() == 4) break;
  }
  nodes.push_back(MakeFirmNode(models, *World().scenario.goal, params));
  ASSERT_EQ(nodes.size(), 5u);
  std::vector<LandmarkObservation> z;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const NodeStabilizer stabilizer(models, nodes[i], params);
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      Rng rng(seed, StreamPurpose::kMonteCarlo, {i, 77});
      const double direction = rng.Uniform(-kPi, kPi);
      const double turn = rng.Uniform01() < 0.5 ? -0.2 : 0.2;
      Pose truth = nodes[i].pose + Pose(0.3 * std::cos(direction), 0.3 * std::sin(direction), turn);
      ASSERT_TRUE(models.IsFree(truth));
      Pose error;
      for (int j = 0; j < 3; ++j) error[j] = 0.02 * rng.Normal();
      Gaussian belief{truth + error, Eigen::Vector3d(4e-4, 4e-4, 4e-4).asDiagonal()};
      EXPECT_FALSE(stabilizer.InFunnel(belief));
      int steps = 0;
      while (steps < params.stabilizer_step_limit && !stabilizer.InFunnel(belief)) {
        const Control u = stabilizer.Compute(belief.mean);
        ASSERT_TRUE(World().motion.WithinLimits(u));
        truth = World().motion.Propagate(truth, u, World().motion.SampleNoise(u, rng));
        ASSERT_TRUE(models.IsFree(truth));
        World().sensor.ObserveNoisy(truth, rng, &z);
        EkfPredict(World().motion, u, &belief);
        UpdateWithObservations(World().sensor, z, params.measurement, &belief);
        ++steps;
      }
      EXPECT_TRUE(stabilizer.InFunnel(belief)) << "node " << i << " seed " << seed << " after " << steps << " steps";
      EXPECT_LT((Position(truth) - Position(nodes[i].pose)).norm(), 0.15) << "node " << i << " seed " << seed;
      EXPECT_LT(std::abs(WrapAngle(truth[2] - nodes[i].pose[2])), 0.15) << "node " << i << " seed " << seed;
    }
  }
}

TEST(FirmControllers, FunnelBounds) {
  const FirmParams params;
  FirmNode node;
  node.pose = Pose(1.0, 2.0, 3.1);
  node.stationary_cov = 1e-4 * Mat3::Identity();
  const NodeStabilizer s(World().models(), node, params);
  Gaussian g{node.pose, node.stationary_cov};
  EXPECT_TRUE(s.InFunnel(g));
  g.mean = node.pose + Pose(0.09, 0.0, 0.0);
  EXPECT_TRUE(s.InFunnel(g));
  g.mean = node.pose + Pose(0.0, 0.11, 0.0);
  EXPECT_FALSE(s.InFunnel(g));
  g.mean = Pose(1.0, 2.0, WrapAngle(3.1 + 0.09));  // across the +-pi seam
  EXPECT_TRUE(s.InFunnel(g));
  g.mean = Pose(1.0, 2.0, WrapAngle(3.1 + 0.11));
  EXPECT_FALSE(s.InFunnel(g));
  g.mean = node.pose;
  g.cov = 1.3e-4 * Mat3::Identity();  // trace 3.9e-4 <= 3 x 3e-4 + 1e-4
  EXPECT_TRUE(s.InFunnel(g));
  g.cov = 3.7e-4 * Mat3::Identity();  // trace 1.11e-3 > 1e-3
  EXPECT_FALSE(s.InFunnel(g));
}

// ---- Dynamic programming ----

FirmRoadmap HandMadeGraph(const std::vector<FirmEdge>& edges, int n_nodes) {
  FirmRoadmap rm;
  rm.nodes.resize(n_nodes);
  rm.edges = edges;
  rm.Index();
  return rm;
}

FirmEdge Edge(int from, int to, double cost, double p) {
  FirmEdge e;
  e.from = from;
  e.to = to;
  e.cost = cost;
  e.success_prob = p;
  return e;
}

// Nodes: 0 start, 1 goal, 2 a detour, 3 isolated. The direct edge 0 -> 1 is cheap (1) but fails half the
// time: 1 + 0.5 x 200 = 101, so the safe detour 0 -> 2 -> 1 (2 + 3 = 5) wins. With a failure cost of 4
// the risky edge wins (1 + 0.5 x 4 = 3).
TEST(FirmPolicy, ValueIterationOnAHandMadeGraph) {
  const FirmRoadmap rm = HandMadeGraph(
      {Edge(0, 1, 1.0, 0.5), Edge(0, 2, 2.0, 1.0), Edge(2, 1, 3.0, 1.0), Edge(1, 0, 1.0, 1.0), Edge(2, 0, 0.5, 1.0)},
      4);
  const FirmPolicy safe = SolveFirmPolicy(rm, 1, 200.0);
  EXPECT_EQ(safe.goal, 1);
  EXPECT_EQ(safe.cost_to_go[1], 0.0);
  EXPECT_DOUBLE_EQ(safe.cost_to_go[2], 3.0);
  EXPECT_DOUBLE_EQ(safe.cost_to_go[0], 5.0);
  EXPECT_EQ(safe.cost_to_go[3], std::numeric_limits<double>::infinity());
  EXPECT_EQ(safe.next_edge, (std::vector<int>{1, -1, 2, -1}));
  EXPECT_EQ(PolicyPath(rm, safe, 0), (std::vector<int>{0, 2, 1}));
  EXPECT_EQ(PolicyPath(rm, safe, 1), (std::vector<int>{1}));
  EXPECT_TRUE(PolicyPath(rm, safe, 3).empty());
  EXPECT_GE(safe.iterations, 2);

  const FirmPolicy risky = SolveFirmPolicy(rm, 1, 4.0);
  EXPECT_DOUBLE_EQ(risky.cost_to_go[0], 3.0);
  EXPECT_EQ(risky.next_edge[0], 0);
  EXPECT_EQ(PolicyPath(rm, risky, 0), (std::vector<int>{0, 1}));
}

// Uncertain edges compose as J = c + p J(next) + (1 - p) F; edges that never succeed are unusable; equal
// alternatives go to the lowest edge index.
TEST(FirmPolicy, ExpectedCostsUnusableEdgesAndTies) {
  const FirmRoadmap rm = HandMadeGraph({Edge(0, 2, 1.0, 0.9), Edge(2, 1, 1.0, 0.9), Edge(3, 1, 0.1, 0.0),
                                        Edge(4, 1, 2.0, 1.0), Edge(4, 1, 2.0, 1.0), Edge(4, 2, 1.0, 1.0)},
                                       5);
  const FirmPolicy p = SolveFirmPolicy(rm, 1, 200.0);
  EXPECT_DOUBLE_EQ(p.cost_to_go[2], 1.0 + 0.1 * 200.0);
  EXPECT_DOUBLE_EQ(p.cost_to_go[0], 1.0 + 0.9 * 21.0 + 0.1 * 200.0);
  EXPECT_EQ(p.cost_to_go[3], std::numeric_limits<double>::infinity());
  EXPECT_EQ(p.next_edge[3], -1);
  EXPECT_DOUBLE_EQ(p.cost_to_go[4], 2.0);
  EXPECT_EQ(p.next_edge[4], 3);
}

// A stabilizer timeout means the same to dynamic programming as to execution (FirmParams::
// stabilizer_timeout). The direct edge 0 -> 1 (cost 1) reaches the funnel half the time; of the other
// half, 0.4 timed out near the goal and 0.1 collided. kFail: every failure is terminal, 1 + 0.5 x 200 =
// 101 > the safe detour's 5. kContinue: a timeout arrives at the node and the policy goes on from there,
// so only the collisions are terminal: 1 + 0.9 x 0 + 0.1 x 200 = 21; still the detour. With a failure
// cost of 20: kFail prices the edge 11 (detour 5 wins), kContinue 3 (the edge wins).
TEST(FirmPolicy, TimeoutsArePricedAsExecutionTreatsThem) {
  FirmEdge direct = Edge(0, 1, 1.0, 0.5);
  direct.collision_prob = 0.1;
  const FirmRoadmap rm = HandMadeGraph({direct, Edge(0, 2, 2.0, 1.0), Edge(2, 1, 3.0, 1.0)}, 3);
  FirmParams fail;
  fail.stabilizer_timeout = FirmParams::TimeoutPolicy::kFail;
  FirmParams go_on;
  go_on.stabilizer_timeout = FirmParams::TimeoutPolicy::kContinue;
  fail.failure_cost = go_on.failure_cost = 200.0;
  EXPECT_DOUBLE_EQ(SolveFirmPolicy(rm, 1, fail).cost_to_go[0], 5.0);
  EXPECT_DOUBLE_EQ(SolveFirmPolicy(rm, 1, go_on).cost_to_go[0], 5.0);
  fail.failure_cost = go_on.failure_cost = 20.0;
  const FirmPolicy f = SolveFirmPolicy(rm, 1, fail);
  const FirmPolicy c = SolveFirmPolicy(rm, 1, go_on);
  EXPECT_DOUBLE_EQ(f.cost_to_go[0], 5.0);
  EXPECT_EQ(f.next_edge[0], 1);
  EXPECT_DOUBLE_EQ(c.cost_to_go[0], 1.0 + 0.1 * 20.0);
  EXPECT_EQ(c.next_edge[0], 0);
  // The execution step limit of an edge is the one its Monte Carlo statistics were taken with.
  EXPECT_EQ(EdgeStepLimit(40, FirmParams{}), 80 + FirmParams{}.stabilizer_step_limit);
}

TEST(FirmPolicy, PolicyPathStopsOnACycle) {
  const FirmRoadmap rm = HandMadeGraph({Edge(0, 2, 1.0, 1.0), Edge(2, 0, 1.0, 1.0), Edge(2, 1, 1.0, 1.0)}, 3);
  FirmPolicy cyclic;
  cyclic.goal = 1;
  cyclic.cost_to_go = {1.0, 0.0, 1.0};
  cyclic.next_edge = {0, -1, 1};
  EXPECT_TRUE(PolicyPath(rm, cyclic, 0).empty());
  EXPECT_TRUE(PolicyPath(rm, cyclic, 7).empty());
}

// ---- The six_corridor roadmap (built once, shared by the tests below) ----

// 150 sampled nodes: random sampling rarely puts nodes in every narrow passage of six_corridor with 80
// (start and goal are connected for 4 of 10 seeds at 80 nodes, 10 of 10 at 150; see profiles/FIRM.md).
constexpr int kSampledNodes = 150;
constexpr std::uint64_t kSeed = 1;

FirmParams CheapParams() {
  FirmParams p;
  p.monte_carlo_runs = 5;
  return p;
}

std::vector<Pose> MissionPoses() {
  std::vector<Pose> poses = SampledPoses(kSampledNodes, kSeed, CheapParams());
  poses.push_back(*World().scenario.start);
  poses.push_back(*World().scenario.goal);
  return poses;
}

const FirmRoadmap& SixCorridorRoadmap() {
  static const FirmRoadmap rm = [] {
    const TbbExecutor ex(2);
    return BuildFirmRoadmap(World().models(), MissionPoses(), CheapParams(), kSeed, ex);
  }();
  return rm;
}

// The single slow test: BuildFirmRoadmap over 150 sampled nodes plus start and goal (5 Monte Carlo runs
// per edge); the policy leads from start to goal along roadmap edges.
TEST(FirmRoadmapSixCorridor, ConnectsStartToGoal) {
  const FirmRoadmap& rm = SixCorridorRoadmap();
  ASSERT_EQ(rm.nodes.size(), static_cast<std::size_t>(kSampledNodes + 2));
  const int start = kSampledNodes, goal = kSampledNodes + 1;
  EXPECT_GT(rm.edges.size(), rm.nodes.size());
  for (std::size_t e = 1; e < rm.edges.size(); ++e) {
    const FirmEdge& a = rm.edges[e - 1];
    const FirmEdge& b = rm.edges[e];
    EXPECT_TRUE(a.from < b.from || (a.from == b.from && a.to < b.to)) << "edges sorted by (from, to)";
  }
  for (const FirmEdge& e : rm.edges) {
    EXPECT_EQ(e.runs, 5);
    EXPECT_GE(e.success_prob, 0.0);
    EXPECT_LE(e.success_prob, 1.0);
    EXPECT_GE(e.collision_prob, 0.0);
    EXPECT_LE(e.success_prob + e.collision_prob, 1.0 + 1e-12);
    EXPECT_GT(e.cost, 0.0);
    EXPECT_GT(e.nominal_steps, 0);
    EXPECT_GE(rm.FindEdge(e.to, e.from), 0) << "every edge has its reverse";
  }
  const FirmPolicy policy = SolveFirmPolicy(rm, goal, CheapParams().failure_cost);
  const std::vector<int> path = PolicyPath(rm, policy, start);
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.front(), start);
  EXPECT_EQ(path.back(), goal);
  for (std::size_t i = 1; i < path.size(); ++i) EXPECT_GE(rm.FindEdge(path[i - 1], path[i]), 0);
  EXPECT_LT(policy.cost_to_go[start], CheapParams().failure_cost);
}

// After a recovery the localized belief joins the roadmap (edges both ways) and the policy reaches the goal.
TEST(FirmRoadmapSixCorridor, AddBeliefNodeJoinsALocalizedBelief) {
  FirmRoadmap rm = SixCorridorRoadmap();
  const std::size_t edges_before = rm.edges.size();
  const Gaussian localized{*World().scenario.kidnap, Eigen::Vector3d(4e-4, 4e-4, 1e-4).asDiagonal()};
  const int node = AddBeliefNode(&rm, World().models(), localized, CheapParams(), kSeed, Serial());
  EXPECT_EQ(node, kSampledNodes + 2);
  EXPECT_EQ(rm.nodes[node].stationary_cov, localized.cov);
  EXPECT_TRUE(rm.nodes[node].observable);
  ASSERT_GT(rm.edges.size(), edges_before);
  for (std::size_t e = edges_before; e < rm.edges.size(); ++e)
    EXPECT_TRUE(rm.edges[e].from == node || rm.edges[e].to == node);
  const FirmPolicy policy = SolveFirmPolicy(rm, kSampledNodes + 1, CheapParams().failure_cost);
  const std::vector<int> path = PolicyPath(rm, policy, node);
  ASSERT_FALSE(path.empty());
  EXPECT_EQ(path.back(), kSampledNodes + 1);
}

// The Monte Carlo statistics are a function of the seed alone: bit-identical with the serial executor
// and with two TBB threads (roadmap and an added belief node).
TEST(FirmRoadmapSixCorridor, MonteCarloIsIdenticalAcrossExecutors) {
  const FirmParams params = CheapParams();
  std::vector<Pose> poses = SampledPoses(30, 11, params);
  poses.push_back(*World().scenario.start);
  const TbbExecutor tbb(2);
  FirmRoadmap serial = BuildFirmRoadmap(World().models(), poses, params, 11, Serial());
  FirmRoadmap parallel = BuildFirmRoadmap(World().models(), poses, params, 11, tbb);
  // A different seed gives different statistics on the same edges (the seed reaches the streams).
  const FirmRoadmap other = BuildFirmRoadmap(World().models(), poses, params, 12, tbb);
  ASSERT_EQ(other.edges.size(), serial.edges.size());
  int differ = 0;
  for (std::size_t e = 0; e < other.edges.size(); ++e) differ += other.edges[e].cost != serial.edges[e].cost ? 1 : 0;
  EXPECT_GT(differ, 0);

  const Gaussian belief{Pose(14.5, 33.0, 1.0), 1e-4 * Mat3::Identity()};
  AddBeliefNode(&serial, World().models(), belief, params, 11, Serial());
  AddBeliefNode(&parallel, World().models(), belief, params, 11, tbb);
  ASSERT_EQ(serial.nodes.size(), parallel.nodes.size());
  for (std::size_t i = 0; i < serial.nodes.size(); ++i) {
    EXPECT_EQ(serial.nodes[i].pose, parallel.nodes[i].pose);
    EXPECT_EQ(serial.nodes[i].stationary_cov, parallel.nodes[i].stationary_cov);
  }
  ASSERT_EQ(serial.edges.size(), parallel.edges.size());
  ASSERT_GT(serial.edges.size(), other.edges.size());
  for (std::size_t e = 0; e < serial.edges.size(); ++e) {
    const FirmEdge& a = serial.edges[e];
    const FirmEdge& b = parallel.edges[e];
    EXPECT_EQ(a.from, b.from);
    EXPECT_EQ(a.to, b.to);
    EXPECT_EQ(a.cost, b.cost) << "edge " << e;
    EXPECT_EQ(a.success_prob, b.success_prob) << "edge " << e;
    EXPECT_EQ(a.runs, b.runs);
    EXPECT_EQ(a.length_m, b.length_m);
    EXPECT_EQ(a.nominal_steps, b.nominal_steps);
  }
}

// ---- Files ----

void ExpectSameRoadmap(const FirmRoadmap& a, const FirmRoadmap& b) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_EQ(a.nodes[i].pose, b.nodes[i].pose) << "node " << i;
    EXPECT_EQ(a.nodes[i].stationary_cov, b.nodes[i].stationary_cov) << "node " << i;
    EXPECT_EQ(a.nodes[i].observable, b.nodes[i].observable) << "node " << i;
    EXPECT_EQ(a.nodes[i].visible_landmarks, b.nodes[i].visible_landmarks) << "node " << i;
  }
  ASSERT_EQ(a.edges.size(), b.edges.size());
  for (std::size_t e = 0; e < a.edges.size(); ++e) {
    EXPECT_EQ(a.edges[e].from, b.edges[e].from) << "edge " << e;
    EXPECT_EQ(a.edges[e].to, b.edges[e].to) << "edge " << e;
    EXPECT_EQ(a.edges[e].cost, b.edges[e].cost) << "edge " << e;
    EXPECT_EQ(a.edges[e].success_prob, b.edges[e].success_prob) << "edge " << e;
    EXPECT_EQ(a.edges[e].runs, b.edges[e].runs) << "edge " << e;
    EXPECT_EQ(a.edges[e].length_m, b.edges[e].length_m) << "edge " << e;
    EXPECT_EQ(a.edges[e].nominal_steps, b.edges[e].nominal_steps) << "edge " << e;
  }
  EXPECT_EQ(a.out_edges, b.out_edges);
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::path(testing::TempDir()) / ("m3p_firm_test_" + name)).string();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(FirmFiles, SavedRoadmapLoadsBackIdentical) {
  FirmRoadmap rm = SixCorridorRoadmap();
  FirmNode odd;  // values with long decimal expansions and an unobservable node
  odd.pose = Pose(1.0 / 3.0, 2.0 / 7.0, -kPi);
  odd.stationary_cov << 1e-300, 0.0, 0.0, 0.0, 1.0 / 3.0, -1e-12, 0.0, -1e-12, 0.1;  // symmetric, PSD
  odd.observable = false;
  odd.visible_landmarks = 1;
  rm.nodes.push_back(odd);
  rm.edges.push_back(Edge(static_cast<int>(rm.nodes.size()) - 1, 0, 0.1 + 0.2, 1.0 / 3.0));
  rm.Index();
  const std::string path = TempPath("roundtrip.json");
  SaveFirmRoadmap(rm, path, World().scenario);
  RoadmapFileInfo info;
  const FirmRoadmap loaded = LoadFirmRoadmap(path, &info);
  EXPECT_EQ(info.scenario, "six_corridor");
  EXPECT_EQ(info.version, 2);
  EXPECT_EQ(info.geometry_fingerprint, ScenarioGeometryFingerprint(World().scenario));
  ExpectSameRoadmap(rm, loaded);
  std::filesystem::remove(path);
}

TEST(FirmFiles, LoadNamesTheBadField) {
  FirmRoadmap rm = HandMadeGraph({Edge(0, 1, 1.0, 0.5)}, 2);
  const std::string path = TempPath("bad.json");
  Scenario tiny;
  tiny.name = "tiny";
  SaveFirmRoadmap(rm, path, tiny);
  const std::string good = ReadText(path);
  const auto expect_error = [&](const std::string& text, const std::string& field) {
    WriteText(path, text);
    try {
      LoadFirmRoadmap(path);
      ADD_FAILURE() << "no error for field " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), path);
      EXPECT_EQ(e.field(), field) << e.what();
    }
  };
  const auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  expect_error(replace("\"success_prob\": 0.5", "\"success_prob\": 1.5"), "edges[0].success_prob");
  expect_error(replace("\"to\": 1", "\"to\": 2"), "edges[0].to");
  expect_error(replace("\"observable\": true", "\"observable\": 1"), "nodes[0].observable");
  expect_error(replace("\"version\": 2", "\"version\": 3"), "version");
  expect_error(replace("\"runs\": 0,", ""), "edges[0].runs");
  expect_error("{\"format\": ", "");
  std::filesystem::remove(path);
  EXPECT_THROW(LoadFirmRoadmap(path), InputError);
}

const std::string kAuthorsRoadmap = M3P_SOURCE_DIR "/../shared/data/firm-ompl/FIRMRoadMap_6CorridorWorld.xml";

TEST(FirmFiles, ImportsTheAuthorsRoadmap) {
  if (!std::filesystem::exists(kAuthorsRoadmap)) GTEST_SKIP() << "the authors' roadmap is not at " << kAuthorsRoadmap;
  const FirmRoadmap rm = ImportAuthorsFirmRoadmap(kAuthorsRoadmap);
  EXPECT_EQ(rm.nodes.size(), 142u);
  EXPECT_EQ(rm.edges.size(), 759u);
  // <node id="0" x="1" y="19" theta="1.57" c11="0" ... /> and node 2's c11="2.46039e-07" c12="-2.47652e-06".
  EXPECT_EQ(rm.nodes[0].pose, Pose(1.0, 19.0, 1.57));
  EXPECT_FALSE(rm.nodes[0].observable);
  EXPECT_TRUE(rm.nodes[2].observable);
  EXPECT_EQ(rm.nodes[2].stationary_cov(0, 0), 2.46039e-07);
  EXPECT_EQ(rm.nodes[2].stationary_cov(0, 1), -2.47652e-06);
  // <edge startVertexID="10" endVertexID="3" successProb="1" cost="0.0318276" />
  const int e = rm.FindEdge(10, 3);
  ASSERT_GE(e, 0);
  EXPECT_EQ(rm.edges[e].success_prob, 1.0);
  EXPECT_EQ(rm.edges[e].cost, 0.0318276);
  EXPECT_EQ(rm.edges[rm.FindEdge(3, 10)].success_prob, 0.5);
  for (const FirmEdge& edge : rm.edges)
    EXPECT_EQ(edge.length_m, (Position(rm.nodes[edge.from].pose) - Position(rm.nodes[edge.to].pose)).norm());
  // The imported roadmap is usable by dynamic programming (node 1 reaches node 0).
  const FirmPolicy policy = SolveFirmPolicy(rm, 0, 200.0);
  EXPECT_TRUE(std::isfinite(policy.cost_to_go[1]));
  EXPECT_FALSE(PolicyPath(rm, policy, 1).empty());
}

TEST(FirmFiles, ImportMapsNonContiguousIdsAndReportsErrors) {
  const std::string path = TempPath("authors.xml");
  const std::string cov = R"(c11="1e-4" c12="0" c13="0" c21="0" c22="2e-4" c23="0" c31="0" c32="0" c33="3e-4")";
  WriteText(path,
            "<?xml version=\"1.0\" ?>\n<Nodes>\n  <!-- a <node> in a comment is skipped -->\n"
            "  <node id=\"7\" x=\"1\" y=\"2\" theta=\"0.5\" " +
                cov +
                " />\n"
                "  <node id='3' x = \"4\" y=\"6\" theta=\"-1\" " +
                cov +
                "/>\n</Nodes>\n<Edges>\n"
                "  <edge startVertexID=\"3\" endVertexID=\"7\" successProb=\"0.25\" cost=\"12.5\" />\n</Edges>\n");
  const FirmRoadmap rm = ImportAuthorsFirmRoadmap(path);
  ASSERT_EQ(rm.nodes.size(), 2u);
  EXPECT_EQ(rm.nodes[0].pose, Pose(1, 2, 0.5));
  EXPECT_EQ(rm.nodes[1].pose, Pose(4, 6, -1));
  EXPECT_EQ(rm.nodes[1].stationary_cov, Eigen::Vector3d(1e-4, 2e-4, 3e-4).asDiagonal().toDenseMatrix());
  ASSERT_EQ(rm.edges.size(), 1u);
  EXPECT_EQ(rm.edges[0].from, 1);
  EXPECT_EQ(rm.edges[0].to, 0);
  EXPECT_EQ(rm.edges[0].success_prob, 0.25);
  EXPECT_EQ(rm.edges[0].cost, 12.5);
  EXPECT_EQ(rm.edges[0].length_m, 5.0);

  WriteText(path, "<node id=\"1\" x=\"1\" y=\"2\" theta=\"0\" " + cov +
                      "/>\n"
                      "<edge startVertexID=\"1\" endVertexID=\"9\" successProb=\"1\" cost=\"1\"/>\n");
  try {
    ImportAuthorsFirmRoadmap(path);
    ADD_FAILURE() << "an edge to an unknown id was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "line 2: edge.endVertexID") << e.what();
  }
  WriteText(path, "<node id=\"1\" x=\"1\" y=\"abc\" theta=\"0\" " + cov + "/>\n");
  try {
    ImportAuthorsFirmRoadmap(path);
    ADD_FAILURE() << "a bad number was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "line 1: node.y") << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
