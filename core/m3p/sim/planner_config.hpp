#pragma once
// Everything about an episode that is a choice of the planner rather than a fact of the world.
// An episode is a function of (Scenario, PlannerConfig, seed). Defaults are documented in
// profiles/ALGORITHMS.md.

#include <string>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/belief/lost_detector.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/planning/ceres_smoother.hpp"
#include "m3p/planning/multimodal_planner.hpp"
#include "m3p/planning/roadmap_nodes.hpp"
#include "m3p/planning/uniqueness_graph.hpp"

namespace m3p {

struct ExecutionParams {
  int max_steps = 6000;                          ///< step limit of a recovery (dt each)
  int lookahead_steps = 10;                      ///< foresee mode collisions this many steps ahead ...
  int min_steps_between_lookahead_replans = 10;  ///< ... but replan for them at most this often
  bool remove_impossible_modes = true;           ///< drop modes whose mean is inside an obstacle
  double correct_position_m = 0.5;               ///< "correct": surviving mode this close to the truth ...
  double correct_heading_rad = 0.3;              ///< ... in position and heading
};

/// The full mission (sim/mission.hpp): FIRM from the start, the kidnapping, the recovery, FIRM again.
struct MissionParams {
  int max_steps = 20000;          ///< the whole mission's step limit
  int default_kidnap_step = 400;  ///< kidnap after this many steps when the scenario sets no trigger
  bool kidnap = true;             ///< false: no kidnapping (a plain FIRM run)
};

/// The shadow particle filter (sim/shadow_filter.hpp): the particle filter of `particle_filter` run
/// beside the mixture on the same controls and observations, recorded in RecoveryRecord::shadow_pf.
struct ShadowFilterParams {
  bool enabled = false;
};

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
  ExecutionParams execution;
  LostDetectorParams lost_detector;
  FirmParams firm;                       ///< the Gaussian planner of the full mission
  MissionParams mission;                 ///< the full mission's limits
  ParticleFilterParams particle_filter;  ///< the particle-filter baseline (measurement rules: gmm.measurement)
  ShadowFilterParams shadow_pf;
};

}  // namespace m3p
