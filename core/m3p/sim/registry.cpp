#include "m3p/sim/registry.hpp"

#include "m3p/belief/mixture_belief.hpp"
#include "m3p/belief/particle_belief.hpp"
#include "m3p/planning/greedy_localization.hpp"
#include "m3p/planning/nbm3p_decision.hpp"
#include "m3p/planning/oracle_planner.hpp"
#include "m3p/planning/pomcp.hpp"
#include "m3p/sim/oracle_bound.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

Nbm3pParams Nbm3pParamsOf(const PlannerConfig& config) {
  Nbm3pParams p = config.nbm3p;
  p.rollout.lookahead_steps = config.execution.lookahead_steps;
  p.rollout.unprotected_steps = config.execution.min_steps_between_lookahead_replans;
  p.rollout.remove_impossible_modes = config.execution.remove_impossible_modes;
  return p;
}

namespace {

// The decision procedure of NBM3P and the random policy (planning/nbm3p_decision.hpp) around `planner`.
std::unique_ptr<RecoveryPlanner> CandidatePlanner(std::unique_ptr<MultiModalPlanner> planner,
                                                  const PlannerConfig& config, bool final_choice) {
  Nbm3pDecisionParams d;
  d.exploration = config.exploration;
  d.exploration.bump_sensing = config.execution.bump_sensing;
  if (config.execution.bump_sensing) {
    d.exploration.max_drive_m = config.exploration.bump_max_drive_m;
    d.exploration.max_uninformative_motions = config.exploration.bump_max_uninformative_motions;
  }
  d.measurement = config.gmm.measurement;
  d.distinguish = config.nbm3p.distinguish;
  d.targets_per_mode = config.nbm3p.targets_per_mode;
  d.fallback_targets_per_mode = config.execution.fallback_targets_per_mode;
  d.bump_sensing = config.execution.bump_sensing;
  d.final_choice = final_choice;
  return std::make_unique<CandidatePolicyPlanner>(std::move(planner), std::move(d));
}

// What NBM3P's candidate machinery reads (targets, RRT*, post-processing, controls, exploration).
const std::vector<std::string>& CandidateReads() {
  static const std::vector<std::string> reads{"rrt.",
                                              "targets.",
                                              "distinguish.",
                                              "uniqueness.",
                                              "controls",
                                              "tracking.",
                                              "post_process",
                                              "ceres.",
                                              "exploration.",
                                              "nbm3p.align_final_heading",
                                              "nbm3p.target_rule",
                                              "nbm3p.targets_per_mode",
                                              "nbm3p.skip_visited_targets",
                                              "nbm3p.max_candidate_modes",
                                              "nbm3p.candidate_spacing_m",
                                              "nbm3p.candidate_spacing_rad",
                                              "nbm3p.candidates_per_mode",
                                              "execution.fallback_targets_per_mode"};
  return reads;
}

// MLH plans from the heaviest mode alone, once per target: the source-mode and variant settings are not
// its to read.
const std::vector<std::string>& MlhReads() {
  static const std::vector<std::string> reads = [] {
    std::vector<std::string> r;
    for (const std::string& x : CandidateReads())
      if (x != "nbm3p.max_candidate_modes" && x != "nbm3p.candidate_spacing_m" && x != "nbm3p.candidate_spacing_rad" &&
          x != "nbm3p.candidates_per_mode")
        r.push_back(x);
    return r;
  }();
  return reads;
}

std::vector<std::string> Join(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

GreedyLocalizationParams GreedyOf(const PlannerConfig& c) {
  GreedyLocalizationParams g;
  g.search = c.local_search;
  g.measurement = c.gmm.measurement;
  g.max_collision_risk = c.exploration.max_collision_risk;
  g.bump_sensing = c.execution.bump_sensing;
  return g;
}

std::vector<PlannerRegistration> MakePlanners() {
  std::vector<PlannerRegistration> v;
  v.push_back({"nbm3p",
               "NBM3P: a disambiguating target per mode, one RRT* policy per mode, every policy rolled out from "
               "every mode, the most informative within the risk bound (Algorithms 3-6)",
               "Agarwal, Tamjidi and Chakravorty, M3P: the case of a kidnapped robot",
               Join(CandidateReads(), {"nbm3p.", "rollout.", "gmm.", "execution.lookahead_skips_accepted_modes",
                                       "execution.remove_impossible_modes"}),
               [](const PlannerConfig& c) {
                 const Nbm3pParams p = Nbm3pParamsOf(c);
                 const bool paper = p.selection == PolicySelection::kPaper;
                 return CandidatePlanner(std::make_unique<Nbm3pPlanner>(p), c, paper);
               }});
  v.push_back({"random",
               "the random policy of the paper's Remark 1: NBM3P's targets and candidates, one drawn at random",
               "Agarwal, Tamjidi and Chakravorty, Remark 1", CandidateReads(), [](const PlannerConfig& c) {
                 return CandidatePlanner(std::make_unique<RandomPolicyPlanner>(Nbm3pParamsOf(c)), c, false);
               }});
  // --- The field's baselines (issue 21; planning/greedy_localization.hpp, profiles/ALGORITHMS.md) ---
  v.push_back({"random_walk",
               "the naive random policy: exploratory motions drawn at random among those within the risk bound",
               "the random-walk baseline of active localization",
               {"exploration.max_drive_m", "exploration.max_collision_risk"},
               [](const PlannerConfig& c) -> std::unique_ptr<RecoveryPlanner> {
                 ExplorationParams xp = c.exploration;
                 xp.bump_sensing = c.execution.bump_sensing;
                 return std::make_unique<RandomWalkPlanner>(xp, c.gmm.measurement);
               }});
  v.push_back({"mlh",
               "the most-likely-hypothesis heuristic: the heaviest mode's distinguishing target, one RRT* policy, "
               "no rollouts",
               "Nourbakhsh, Powers and Birchfield 1995; Cassandra, Kaelbling and Kurien 1996", MlhReads(),
               [](const PlannerConfig& c) {
                 return CandidatePlanner(std::make_unique<MostLikelyPlanner>(Nbm3pParamsOf(c)), c, false);
               }});
  v.push_back({"nearest_informative",
               "greedy localization: to the nearest place, by path length, where two hypotheses would be told apart",
               "Mudgal, Tovey and Koenig 2004",
               {"local_search.", "exploration.max_collision_risk"},
               [](const PlannerConfig& c) -> std::unique_ptr<RecoveryPlanner> {
                 return std::make_unique<NearestInformativePlanner>(GreedyOf(c));
               }});
  v.push_back({"entropy_greedy",
               "active Markov localization: the local motion minimising the expected entropy after it plus a travel "
               "cost",
               "Burgard, Fox and Thrun 1997",
               {"local_search.", "entropy_greedy.", "exploration.max_collision_risk"},
               [](const PlannerConfig& c) -> std::unique_ptr<RecoveryPlanner> {
                 return std::make_unique<EntropyGreedyPlanner>(GreedyOf(c), c.entropy_greedy);
               }});
  v.push_back({"pomcp",
               "POMCP: Monte-Carlo tree search over histories of exploratory motions and what the robot would "
               "see, UCB1 in the tree, random rollouts, a reward at localization, root-parallel trees",
               "Silver and Veness 2010",
               {"pomcp.", "local_search.", "exploration.max_collision_risk"},
               [](const PlannerConfig& c) -> std::unique_ptr<RecoveryPlanner> {
                 ExplorationParams xp = c.exploration;
                 xp.bump_sensing = c.execution.bump_sensing;
                 xp.max_drive_m = c.pomcp.max_drive_m;
                 return std::make_unique<PomcpPlanner>(c.pomcp, xp, c.gmm.measurement, c.local_search);
               }});
  // The optimal bound's witness: it is told the truth (planning/oracle_planner.hpp). Not a baseline.
  v.push_back({"oracle",
               "CHEATS, knows the true pose: drives the shortest path that contradicts every wrong hypothesis (the "
               "optimal bound's witness, planning/oracle.hpp)",
               "Dudek, Romanik and Whitesides 1998 (the optimal verification tour)",
               {"oracle."},
               [](const PlannerConfig& c) -> std::unique_ptr<RecoveryPlanner> {
                 OraclePlannerParams p;
                 p.oracle = c.oracle;
                 p.rules = OracleRulesOf(c);
                 p.correct_position_m = c.execution.correct_position_m;
                 p.correct_heading_rad = c.execution.correct_heading_rad;
                 // The rare fallback decides as nearest_informative with m3p's default search (the oracle
                 // reads only oracle.*), on this robot's bumper and filter margins.
                 PlannerConfig defaults;
                 defaults.gmm.measurement = c.gmm.measurement;
                 defaults.execution.bump_sensing = c.execution.bump_sensing;
                 p.fallback = GreedyOf(defaults);
                 return std::make_unique<OraclePlanner>(std::move(p));
               }});
  return v;
}

std::vector<BeliefRegistration> MakeBeliefs() {
  std::vector<BeliefRegistration> v;
  v.push_back(
      {"gmm",
       "the Gaussian mixture, one EKF per mode (Algorithms 1-2; belief/mixture_belief.hpp)",
       // A mode's bump tolerance grows with its covariance (sigmas); a particle has none (bump_tolerance_min_m).
       {"gmm.", "measurement.", "initial_belief.", "execution.remove_impossible_modes", "execution.bump_contact_update",
        "execution.bump_tolerance_sigmas",
        "exploration.max_planning_modes", "exploration.clearance_m", "exploration.constraint_margin_m"},
       [](const RecoveryWorld& w, const PlannerConfig& c, std::uint64_t seed) -> std::unique_ptr<Belief> {
         return std::make_unique<MixtureBelief>(w.map(), w.motion(), w.sensor(), w.scenario().robot_radius_m, c.gmm,
                                                c.initial_belief, c.exploration.max_planning_modes, seed);
       }});
  v.push_back({"particles",
               "the particle filter, its clusters as the modes (belief/particle_belief.hpp)",
               {"pf.", "measurement.", "initial_belief.max_iterations", "initial_belief.stable_iterations"},
               [](const RecoveryWorld& w, const PlannerConfig& c, std::uint64_t seed) -> std::unique_ptr<Belief> {
                 return std::make_unique<ParticleBelief>(
                     w.map(), w.motion(), w.sensor(), w.scenario().robot_radius_m, c.particle_filter, c.gmm.measurement,
                     c.initial_belief.max_iterations, c.initial_belief.stable_iterations, seed);
               }});
  return v;
}

template <typename R>
const R* FindIn(const std::vector<R>& v, std::string_view name) {
  for (const R& r : v)
    if (r.name == name) return &r;
  return nullptr;
}

}  // namespace

const std::vector<PlannerRegistration>& RegisteredPlanners() {
  static const std::vector<PlannerRegistration> planners = MakePlanners();
  return planners;
}

const std::vector<BeliefRegistration>& RegisteredBeliefs() {
  static const std::vector<BeliefRegistration> beliefs = MakeBeliefs();
  return beliefs;
}

const PlannerRegistration* FindRegisteredPlanner(std::string_view name) { return FindIn(RegisteredPlanners(), name); }
const BeliefRegistration* FindRegisteredBelief(std::string_view name) { return FindIn(RegisteredBeliefs(), name); }

std::vector<std::string> RegisteredPlannerNames() {
  std::vector<std::string> out;
  for (const PlannerRegistration& p : RegisteredPlanners()) out.push_back(p.name);
  return out;
}

std::vector<std::string> RegisteredBeliefNames() {
  std::vector<std::string> out;
  for (const BeliefRegistration& b : RegisteredBeliefs()) out.push_back(b.name);
  return out;
}

const std::vector<std::string>& LoopReads() {
  static const std::vector<std::string> reads{"planner",
                                              "belief",
                                              "roadmap.",
                                              "execution.max_steps",
                                              "execution.lookahead_steps",
                                              "execution.min_steps_between_lookahead_replans",
                                              "execution.bumper",
                                              "execution.bump_tolerance_min_m",
                                              "execution.replan_every_change_up_to_modes",
                                              "execution.replan_drop_fraction",
                                              "execution.max_replans",
                                              "execution.max_planning_s",
                                              "execution.correct_position_m",
                                              "execution.correct_heading_rad",
                                              "shadow_pf.",
                                              "lost_detector.",
                                              "firm.",
                                              "mission.",
                                              "oracle."};
  return reads;
}

}  // namespace m3p
