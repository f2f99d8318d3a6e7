#include "m3p/sim/mission.hpp"

#include <chrono>

#include "m3p/belief/lost_detector.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;

enum class Leg { kGoal, kLost, kCollision, kStepLimit, kUnreachable, kGoalFunnelMissed, kEdgeFailed, kNotLocalized };

// Forwards the recovery's callbacks and records the true path.
class RecoveryTap final : public EpisodeObserver {
 public:
  RecoveryTap(MissionObserver* user, std::vector<Pose>* path) : user_(user), path_(path) {}
  void OnInitialBelief(const GaussianMixture& b, const Pose& truth) override {
    if (user_) user_->OnInitialBelief(b, truth);
  }
  void OnReplan(const GaussianMixture& b, const std::vector<int>& targets, const std::vector<CandidatePolicy>& c,
                const PolicyChoice& choice, const ReplanRecord& r) override {
    if (user_) user_->OnReplan(b, targets, c, choice, r);
  }
  void OnStep(int step, const Pose& truth, const GaussianMixture& b) override {
    path_->push_back(truth);
    if (user_) user_->OnStep(step, truth, b);
  }

 private:
  MissionObserver* user_;
  std::vector<Pose>* path_;
};

// Executes the FIRM policy from `node` with the EKF belief *g until the goal's funnel is reached,
// the lost detector fires, the robot collides or the step limit passes. Kidnaps the true robot
// when the trigger fires (once).
class FirmExecutor {
 public:
  FirmExecutor(const RecoveryWorld& world, const FirmParams& firm, const MissionParams& params, std::uint64_t seed,
               MissionObserver* observer, MissionRecord* rec, RobotState* robot, LostDetector* detector)
      : world_(world),
        firm_(firm),
        params_(params),
        seed_(seed),
        observer_(observer),
        rec_(rec),
        robot_(robot),
        detector_(detector),
        models_(world.models()) {}

  Leg Run(const FirmRoadmap& roadmap, const FirmPolicy& policy, int node, Gaussian* g) {
    std::vector<LandmarkObservation> z;
    while (node != policy.goal) {
      const int e = policy.next_edge[node];
      if (e < 0) return Leg::kUnreachable;
      const FirmEdge& edge = roadmap.edges[e];
      const Pose& from = roadmap.nodes[edge.from].pose;
      const Pose& to = roadmap.nodes[edge.to].pose;
      const EdgeController controller(models_, from, EdgeNominalControls(models_, from, to), firm_);
      const NodeStabilizer stabilizer(models_, roadmap.nodes[edge.to], firm_);
      // The edge's step limit is the one its Monte Carlo statistics were taken with, and a timeout
      // means what dynamic programming priced it as (FirmParams::stabilizer_timeout).
      const int step_limit = EdgeStepLimit(static_cast<int>(controller.size()), firm_);
      std::size_t k = 0;
      int steps = 0;
      bool in_funnel = false;
      for (;;) {
        Control u;
        if (k < controller.size()) {
          u = controller.Compute(k++, g->mean);
        } else {
          in_funnel = stabilizer.InFunnel(*g);
          if (in_funnel) break;
          if (steps >= step_limit) {
            ++rec_->stabilizer_timeouts;
            if (firm_.stabilizer_timeout == FirmParams::TimeoutPolicy::kFail) return Leg::kEdgeFailed;
            break;  // kContinue: the policy goes on from the node (its next edge starts there)
          }
          u = stabilizer.Compute(g->mean);
        }
        ++steps;
        const Leg leg = Step(u, g, &z);
        if (leg != Leg::kGoal) return leg;
      }
      node = edge.to;
      if (node == policy.goal && !in_funnel) return Leg::kGoalFunnelMissed;
    }
    return Leg::kGoal;
  }

 private:
  // One control on the true robot and one EKF cycle; kGoal means "go on".
  Leg Step(const Control& u, Gaussian* g, std::vector<LandmarkObservation>* z) {
    if (robot_->step >= params_.max_steps) return Leg::kStepLimit;
    Rng rng(seed_, StreamPurpose::kExecution, {static_cast<std::uint64_t>(robot_->step)});
    const Pose before_step = robot_->truth;
    robot_->truth = world_.motion().Propagate(robot_->truth, u, world_.motion().SampleNoise(u, rng));
    rec_->distance_m += (Position(robot_->truth) - Position(before_step)).norm();
    ++robot_->step;
    if (!models_.IsFree(robot_->truth)) {
      rec_->true_path.push_back(robot_->truth);
      return Leg::kCollision;
    }
    if (params_.kidnap && rec_->kidnapped_at_step < 0 && Triggered()) {
      const Pose before = robot_->truth;
      robot_->truth = *world_.scenario().kidnap;
      rec_->kidnapped_at_step = robot_->step;
      if (observer_) observer_->OnKidnap(robot_->step, before, robot_->truth, *g);
    }
    rec_->true_path.push_back(robot_->truth);
    world_.sensor().ObserveNoisy(robot_->truth, rng, z);
    EkfPredict(world_.motion(), u, g);
    const MeasurementFit fit = UpdateWithObservations(world_.sensor(), *z, firm_.measurement, g);
    if (observer_) observer_->OnFirmStep(robot_->step, robot_->truth, *g);
    if (detector_->Add(fit)) return Leg::kLost;
    return Leg::kGoal;
  }

  bool Triggered() const {
    const std::optional<KidnapTrigger>& t = world_.scenario().kidnap_trigger;
    if (!t) return robot_->step >= params_.default_kidnap_step;
    if (t->after_step && robot_->step >= *t->after_step) return true;
    return t->center && (Position(robot_->truth) - *t->center).norm() <= t->radius_m;
  }

  const RecoveryWorld& world_;
  const FirmParams& firm_;
  const MissionParams& params_;
  std::uint64_t seed_;
  MissionObserver* observer_;
  MissionRecord* rec_;
  RobotState* robot_;
  LostDetector* detector_;
  Models models_;
};

const char* LegName(Leg leg) {
  switch (leg) {
    case Leg::kGoal:
      return "goal";
    case Leg::kLost:
      return "lost";
    case Leg::kCollision:
      return "collision";
    case Leg::kStepLimit:
      return "step_limit";
    case Leg::kUnreachable:
      return "unreachable";
    case Leg::kGoalFunnelMissed:
      return "goal_funnel_missed";
    case Leg::kEdgeFailed:
      return "edge_failed";
    case Leg::kNotLocalized:
      return "not_localized";
  }
  return "?";
}

}  // namespace

int FindOrAddNode(FirmRoadmap* roadmap, const Models& models, const Pose& pose, const FirmParams& firm,
                  std::uint64_t seed, const Executor& executor) {
  for (std::size_t i = 0; i < roadmap->nodes.size(); ++i) {
    const Pose& p = roadmap->nodes[i].pose;
    if ((Position(p) - Position(pose)).norm() < 1e-6 && std::abs(WrapAngle(p[2] - pose[2])) < 1e-6)
      return static_cast<int>(i);
  }
  const FirmNode node = MakeFirmNode(models, pose, firm);
  return AddBeliefNode(roadmap, models, Gaussian{pose, node.stationary_cov}, firm, seed, executor);
}

FirmRoadmap BuildMissionRoadmap(const RecoveryWorld& world, const PlannerConfig& config, const FirmParams& firm,
                                std::uint64_t seed, const Executor& executor) {
  const Scenario& sc = world.scenario();
  if (!sc.start) throw InputError(sc.source, "start", "a start pose is required for the mission");
  if (!sc.goal) throw InputError(sc.source, "goal", "a goal pose is required for the mission");
  // The roadmap nodes of the seed, as many as the uniqueness graph has and more if needed. A minimum above
  // max_nodes would silently become max_nodes: refuse it.
  if (firm.min_nodes > firm.max_nodes)
    throw InputError("planner configuration", "firm.min_nodes",
                     "expected at most firm.max_nodes (" + std::to_string(firm.max_nodes) + "), got " +
                         std::to_string(firm.min_nodes));
  if (sc.min_roadmap_nodes > firm.max_nodes)
    throw InputError(sc.source, "roadmap.min_nodes",
                     "expected at most " + std::to_string(firm.max_nodes) + " (the FIRM max_nodes), got " +
                         std::to_string(sc.min_roadmap_nodes));
  const int floor_count = std::max(sc.min_roadmap_nodes, firm.min_nodes);
  std::vector<Pose> sequence = world.graph().nodes();
  if (static_cast<int>(sequence.size()) < firm.max_nodes) {
    RoadmapNodeParams rp = config.roadmap;
    rp.count = firm.max_nodes;
    sequence = SampleRoadmapNodes(world.map(), sc.robot_radius_m, rp, seed);
  }
  // firm.max_nodes bounds the sampled nodes, the uniqueness graph's included.
  if (static_cast<int>(sequence.size()) > firm.max_nodes) sequence.resize(static_cast<std::size_t>(firm.max_nodes));
  // Grow the prefix until start and goal are connected (geometry only; cheap), then pay for the
  // Monte Carlo statistics once.
  std::vector<Pose> poses;
  for (int count = floor_count;; count += firm.node_batch) {
    const int n = std::min<int>(count, static_cast<int>(sequence.size()));
    poses.assign(sequence.begin(), sequence.begin() + n);
    poses.push_back(*sc.start);
    poses.push_back(*sc.goal);
    const int s = n, g = n + 1;
    if (Reachable(CandidateFirmEdges(world.models(), poses, firm), poses.size(), s, g) ||
        n >= static_cast<int>(sequence.size()))
      break;
  }
  FirmRoadmap roadmap = BuildFirmRoadmap(world.models(), poses, firm, seed, executor);
  // An edge can be free yet fail every Monte Carlo run; then more nodes join, a batch at a time
  // (only their own edges are simulated), until the policy reaches the goal.
  const int start = static_cast<int>(poses.size()) - 2, goal = start + 1;
  std::size_t next = poses.size() - 2;
  while (SolveFirmPolicy(roadmap, goal, firm).next_edge[start] < 0 && next < sequence.size()) {
    for (int k = 0; k < firm.node_batch && next < sequence.size(); ++k, ++next)
      AddFirmNode(&roadmap, world.models(), MakeFirmNode(world.models(), sequence[next], firm), firm, seed, executor);
  }
  return roadmap;
}

MissionRecord RunMission(const RecoveryWorld& world, const PlannerConfig& config, const FirmParams& firm,
                         const MissionParams& params, std::uint64_t seed, const Executor& executor,
                         MissionObserver* observer, const FirmRoadmap* given, FirmRoadmap* offline_roadmap, const RecoveryPlanner* planner) {
  const Clock::time_point t_mission = Clock::now();
  const Scenario& sc = world.scenario();
  if (!sc.start) throw InputError(sc.source, "start", "a start pose is required for the mission");
  if (!sc.goal) throw InputError(sc.source, "goal", "a goal pose is required for the mission");
  if (params.kidnap && !sc.kidnap) throw InputError(sc.source, "kidnap", "a kidnap pose is required for the mission");
  const Models models = world.models();

  MissionRecord rec;
  rec.scenario = sc.name;
  rec.seed = seed;
  rec.threads = executor.NumThreads();

  FirmRoadmap roadmap;
  if (given) {
    roadmap = *given;
    rec.roadmap_loaded = true;
  } else {
    const Clock::time_point t0 = Clock::now();
    roadmap = BuildMissionRoadmap(world, config, firm, seed, executor);
    rec.roadmap_build_s = Seconds(t0, Clock::now());
  }
  // A loaded roadmap may lack the scenario's start and goal (the authors' file has neither): they
  // join it as belief nodes with Monte Carlo edges, like the localized belief later.
  const Clock::time_point t_join = Clock::now();
  const int start_node = FindOrAddNode(&roadmap, models, *sc.start, firm, seed, executor);
  const int goal_node = FindOrAddNode(&roadmap, models, *sc.goal, firm, seed, executor);
  if (given) rec.roadmap_build_s = Seconds(t_join, Clock::now());
  if (offline_roadmap) *offline_roadmap = roadmap;
  rec.roadmap_nodes = static_cast<int>(roadmap.nodes.size());
  rec.roadmap_edges = static_cast<int>(roadmap.edges.size());
  for (const FirmNode& n : roadmap.nodes) rec.roadmap_unobservable_nodes += n.observable ? 0 : 1;
  for (const FirmEdge& e : roadmap.edges) rec.roadmap_mean_edge_success += e.success_prob;
  if (!roadmap.edges.empty()) rec.roadmap_mean_edge_success /= static_cast<double>(roadmap.edges.size());

  Clock::time_point t0 = Clock::now();
  FirmPolicy policy = SolveFirmPolicy(roadmap, goal_node, firm);
  double solve_s = Seconds(t0, Clock::now());
  rec.policy_solve_s = solve_s;
  rec.initial_policy_nodes = PolicyPath(roadmap, policy, start_node);

  RobotState robot{*sc.start, 0};
  rec.true_path.push_back(robot.truth);
  if (observer) observer->OnInitialPolicy(roadmap, rec.initial_policy_nodes, robot.truth);
  Gaussian g{*sc.start, roadmap.nodes[start_node].stationary_cov};
  LostDetector detector(config.lost_detector);
  FirmExecutor firm_exec(world, firm, params, seed, observer, &rec, &robot, &detector);

  Leg leg = firm_exec.Run(roadmap, policy, start_node, &g);
  rec.timeline.push_back({"firm", 0, robot.step, solve_s});

  if (leg == Leg::kLost) {
    rec.lost_detected_at_step = robot.step;
    if (observer) observer->OnLost(robot.step, robot.truth, g);
    RecoveryTap tap(observer, &rec.true_path);
    GaussianMixture belief;
    const int recovery_start = robot.step;
    // The recovery's own step limit applies inside the mission too (and the mission's, whichever is first).
    const int recovery_steps = std::min(config.execution.max_steps, params.max_steps - robot.step);
    rec.recovery = Recover(world, config, seed, executor, &tap, &robot, recovery_steps, &belief, nullptr, planner);
    double replans_s = 0.0;
    for (const ReplanRecord& r : rec.recovery.replans) replans_s += r.compute_s;
    rec.timeline.push_back({"lost", recovery_start, recovery_start, rec.recovery.belief_generation_s});
    rec.timeline.push_back({"nbm3p", recovery_start, robot.step, replans_s});
    rec.recovered = rec.recovery.localized;
    rec.recovery_correct = rec.recovery.correct;
    if (rec.recovery.collided) {
      leg = Leg::kCollision;
    } else if (!rec.recovery.localized) {
      // The mission ends where the recovery did, and says why: the mission's own step limit, or the
      // recovery's ending ("step_limit" of the recovery, "unsolvable", "compute_budget", ...).
      rec.termination = robot.step >= params.max_steps ? "step_limit" : "not_localized";
      leg = Leg::kNotLocalized;  // no FIRM leg follows
    } else {
      // Back to a single Gaussian, joined to the roadmap; a new FIRM policy takes over.
      g = belief[belief.MostLikely()].g;
      t0 = Clock::now();
      const int node = AddBeliefNode(&roadmap, models, g, firm, seed, executor);
      const Clock::time_point t1 = Clock::now();
      policy = SolveFirmPolicy(roadmap, goal_node, firm);
      const Clock::time_point t2 = Clock::now();
      rec.rejoin_s = Seconds(t0, t1);
      rec.policy_solve_s += Seconds(t1, t2);
      rec.final_policy_nodes = PolicyPath(roadmap, policy, node);
      if (observer) observer->OnRejoin(roadmap, node, rec.final_policy_nodes, robot.truth);
      detector.Reset();
      const int firm_start = robot.step;
      leg = firm_exec.Run(roadmap, policy, node, &g);
      rec.timeline.push_back({"firm", firm_start, robot.step, Seconds(t0, t2)});
    }
  }
  if (rec.termination.empty()) rec.termination = LegName(leg);
  // The detector fired again after the recovery (the first FIRM leg's kLost started the recovery).
  if (leg == Leg::kLost) rec.termination = "lost_again";
  rec.collided = leg == Leg::kCollision || rec.recovery.collided;
  rec.steps = robot.step;
  rec.distance_m += rec.recovery.distance_m;
  rec.final_true_pose = robot.truth;
  rec.goal_error_m = (Position(robot.truth) - Position(*sc.goal)).norm();
  // The belief's funnel says "goal"; the mission succeeds only if the true robot is there too.
  if (rec.termination == "goal" && rec.goal_error_m > params.goal_tolerance_m) rec.termination = "false_goal";
  rec.reached_goal = leg == Leg::kGoal && rec.termination == "goal";
  rec.roadmap_nodes = static_cast<int>(roadmap.nodes.size());
  rec.roadmap_edges = static_cast<int>(roadmap.edges.size());
  rec.wall_s = Seconds(t_mission, Clock::now());
  if (observer) observer->OnMissionEnd(rec, roadmap);
  return rec;
}

}  // namespace m3p
