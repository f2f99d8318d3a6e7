#pragma once
// Everything about an episode that is a choice of the planner rather than a fact of the world.
// An episode is a function of (Scenario, PlannerConfig, seed). Defaults are documented in
// profiles/ALGORITHMS.md.

#include <string>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/belief/lost_detector.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/planning/ceres_smoother.hpp"
#include "m3p/planning/exploration.hpp"
#include "m3p/planning/greedy_localization.hpp"
#include "m3p/planning/local_search.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/planning/oracle.hpp"
#include "m3p/planning/pomcp.hpp"
#include "m3p/planning/roadmap_nodes.hpp"
#include "m3p/planning/uniqueness_graph.hpp"

namespace m3p {

struct ExecutionParams {
  int max_steps = 6000;                          ///< step limit of a recovery (dt each)
  int lookahead_steps = 10;                      ///< foresee mode collisions this many steps ahead ...
  int min_steps_between_lookahead_replans = 10;  ///< ... but replan for them at most this often
  /// The look-ahead ignores the modes whose collision the chosen policy's risk already accounts for
  /// (the hypotheses whose own robot collides in its rollouts, at most max_collision_risk of the
  /// weight): the policy is meant to tell them apart by the constraint. false: every mode (the paper).
  bool lookahead_skips_accepted_modes = true;
  bool remove_impossible_modes = true;  ///< drop modes whose mean is inside an obstacle
  /// The episode's robot senses bumps (derived, not a parameter: Scenario::robot_bumper && bumper): a
  /// step that would put the robot disk into an obstacle is not made, the robot stops at the contact
  /// and the bump is a measurement (Belief::Bump), and exploratory motions count a bump as an outcome,
  /// not a risk. false: a collision ends the recovery.
  bool bump_sensing = false;
  /// Use the robot's bumper when it has one (Scenario::robot_bumper); false ignores it: every contact is
  /// a collision that ends the recovery (the paper's c_fail reading). bump_sensing above is derived
  /// from the two when an episode starts (EffectiveConfig, sim/recovery.hpp); it is not a parameter.
  bool bumper = true;
  /// A mode explains a bump when its predicted robot disk, grown by this many sigmas of its predicted
  /// position (at least bump_tolerance_min_m), touches an obstacle; a mode explains a step without a
  /// bump unless its disk, shrunk the same way, does (exploration.constraint_margin_m / the
  /// impossible-mode rule).
  double bump_tolerance_sigmas = 3.0;
  double bump_tolerance_min_m = 0.05;
  /// The bump also updates each kept mode as a measurement of its distance to contact (ApplyBump).
  bool bump_contact_update = true;
  double correct_position_m = 0.5;   ///< "correct": surviving mode this close to the truth ...
  double correct_heading_rad = 0.3;  ///< ... in position and heading
  /// Algorithm 3 replans whenever the number of modes changes. A belief of more than this many modes
  /// replans on a change only once its count has fallen below replan_drop_fraction x the count at the
  /// last replan (a policy chosen because it removes 40 of 60 modes is not re-planned after each one).
  /// A huge value: every change (the paper).
  int replan_every_change_up_to_modes = 16;
  double replan_drop_fraction = 0.75;
  /// When the planner finds no informative candidate within its risk bound, plan again once with this
  /// many targets per mode (the next-best targets) before exploring or giving up (0: no second try).
  int fallback_targets_per_mode = 3;
  // Compute budget of one recovery (0: none). Reaching it ends the recovery ("compute_budget").
  int max_replans = 400;        ///< planning decisions (NBM3P replans and exploratory motions)
  double max_planning_s = 0.0;  ///< planning compute [s]; wall-clock, so a run that hits it is not
                                ///< a function of its seed alone
};

/// The fields of ExecutionParams as parameters (sim/params.cpp mounts them as "execution.*").
const ParamDecls<ExecutionParams>& ExecutionParamDecls();

/// The full mission (sim/mission.hpp): FIRM from the start, the kidnapping, the recovery, FIRM again.
struct MissionParams {
  int max_steps = 20000;          ///< the whole mission's step limit
  int default_kidnap_step = 400;  ///< kidnap after this many steps when the scenario sets no trigger
  bool kidnap = true;             ///< false: no kidnapping (a plain FIRM run)
  /// The mission reaches its goal only where the true robot ends this close to the goal (the belief's
  /// funnel alone can be satisfied by a wrong belief).
  double goal_tolerance_m = 1.0;
};

/// The fields of MissionParams as parameters (sim/params.cpp mounts them as "mission.*").
const ParamDecls<MissionParams>& MissionParamDecls();

/// The shadow particle filter (sim/shadow_filter.hpp): the particle filter of `particle_filter` run
/// beside the mixture on the same controls and observations, recorded in RecoveryRecord::shadow_pf.
struct ShadowFilterParams {
  bool enabled = false;
};

/// The fields of ShadowFilterParams as parameters (sim/params.cpp mounts them as "shadow_pf.*").
const ParamDecls<ShadowFilterParams>& ShadowFilterParamDecls();

/// Every choice of an episode that is not a fact of the world. Each field is declared once, with
/// its name, unit, range and doc, in sim/params.hpp (the registry studies and `m3p run --set` use).
struct PlannerConfig {
  std::string planner = "nbm3p";                 ///< "nbm3p" or "random"
  std::string belief = "gmm";                    ///< "gmm" (the mixture) or "particles" (the particle filter)
  std::string path_post_processor = "shortcut";  ///< "none", "shortcut" or "ceres" (PathPostProcessorNames)
  CeresSmootherParams ceres;                     ///< used when path_post_processor is "ceres"
  GmmParams gmm;
  InitialBeliefParams initial_belief;
  RoadmapNodeParams roadmap;
  UniquenessGraphParams uniqueness;
  Nbm3pParams nbm3p;
  ExplorationParams exploration;
  LocalSearchParams local_search;         ///< nearest_informative and entropy_greedy (planning/local_search.hpp)
  EntropyGreedyParams entropy_greedy;
  PomcpParams pomcp;                      ///< the pomcp baseline (planning/pomcp.hpp)
  OracleParams oracle;                    ///< the optimal bound (evaluation) and the `oracle` planner (planning/oracle.hpp)
  ExecutionParams execution;
  LostDetectorParams lost_detector;
  FirmParams firm;                       ///< the Gaussian planner of the full mission
  MissionParams mission;                 ///< the full mission's limits
  ParticleFilterParams particle_filter;  ///< the particle-filter baseline (measurement rules: gmm.measurement)
  ShadowFilterParams shadow_pf;
};

}  // namespace m3p
