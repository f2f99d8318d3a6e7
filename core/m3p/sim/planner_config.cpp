#include "m3p/sim/planner_config.hpp"

namespace m3p {

const ParamDecls<ExecutionParams>& ExecutionParamDecls() {
  static const ParamDecls<ExecutionParams> decls = [] {
    ParamDecls<ExecutionParams> d;
    // --- Receding horizon (Algorithm 3) ---
    d.Int("max_steps", "steps", 1, 100000000, "step limit of a recovery", &ExecutionParams::max_steps);
    d.Int("lookahead_steps", "steps", 0, 100000, "foresee mode collisions this many steps ahead",
          &ExecutionParams::lookahead_steps);
    d.Int("min_steps_between_lookahead_replans", "steps", 0, 100000,
          "replan for a foreseen collision at most this often", &ExecutionParams::min_steps_between_lookahead_replans);
    d.Bool("remove_impossible_modes", "drop impossible modes (gmm.impossible_rule)",
           &ExecutionParams::remove_impossible_modes);
    d.Bool("bumper",
           "use the robot's bumper when the scenario's robot has one (robot.bumper): a step into an obstacle is "
           "not made and the bump is a measurement; false: a collision ends the recovery (the paper's reading)",
           &ExecutionParams::bumper);
    d.Real("bump_tolerance_sigmas", "", 0, 100,
           "a mode explains a bump when its predicted disk, grown by this many position sigmas, touches",
           &ExecutionParams::bump_tolerance_sigmas);
    d.Real("bump_tolerance_min_m", "m", 0, 10, "... grown by at least this much",
           &ExecutionParams::bump_tolerance_min_m);
    d.Bool("bump_contact_update", "a bump also updates each kept mode with its distance to contact (an EKF update)",
           &ExecutionParams::bump_contact_update);
    d.Bool("lookahead_skips_accepted_modes",
           "the look-ahead lets be the modes whose collision the chosen policy's risk accepted",
           &ExecutionParams::lookahead_skips_accepted_modes);
    d.Int("replan_every_change_up_to_modes", "modes", 0, 1000000000,
          "replan on every change of the mode count up to this many modes (the paper: always) ...",
          &ExecutionParams::replan_every_change_up_to_modes).Probe("0");
    d.Real("replan_drop_fraction", "", 0, 1,
           "... above it, once the count fell below this fraction of the count at the last replan",
           &ExecutionParams::replan_drop_fraction).Probe("0.01");
    d.Int("fallback_targets_per_mode", "targets", 0, 1000,
          "nothing informative within the risk bound: plan again once with this many targets per mode",
          &ExecutionParams::fallback_targets_per_mode).Probe("0");
    d.Int("max_replans", "", 0, 100000000,
          "compute budget: planning decisions per recovery (0: none); then compute_budget",
          &ExecutionParams::max_replans).Probe("1");
    d.Real("max_planning_s", "s", 0, 1e9,
           "compute budget: planning compute per recovery (0: none; wall-clock, not seed-determined)",
           &ExecutionParams::max_planning_s).Probe("1e-6");
    d.Real("correct_position_m", "m", 0, 1e6, "correct = surviving mode this close to the truth",
           &ExecutionParams::correct_position_m).Probe("0.001");
    d.Real("correct_heading_rad", "rad", 0, kPi, "... and within this heading error",
           &ExecutionParams::correct_heading_rad).Probe("0.0001");
    return d;
  }();
  return decls;
}

const ParamDecls<ShadowFilterParams>& ShadowFilterParamDecls() {
  static const ParamDecls<ShadowFilterParams> decls = [] {
    ParamDecls<ShadowFilterParams> d;
    // --- The particle-filter baseline (belief = particles, and the shadow filter) ---
    d.Bool("enabled",
           "run the particle filter beside the belief on the same controls and observations (record: shadow_pf)",
           &ShadowFilterParams::enabled);
    return d;
  }();
  return decls;
}

const ParamDecls<MissionParams>& MissionParamDecls() {
  static const ParamDecls<MissionParams> decls = [] {
    ParamDecls<MissionParams> d;
    d.Int("max_steps", "steps", 1, 100000000, "the whole mission's step limit", &MissionParams::max_steps);
    d.Int("default_kidnap_step", "steps", 0, 100000000,
          "kidnap after this many steps when the scenario sets no trigger", &MissionParams::default_kidnap_step);
    d.Bool("kidnap", "kidnap the robot on the way (false: a plain FIRM run)", &MissionParams::kidnap);
    d.Real("goal_tolerance_m", "m", 0, 1000,
           "the goal counts as reached only where the true robot ends this close to it (beside the belief's funnel)",
           &MissionParams::goal_tolerance_m).Probe("0.001");
    return d;
  }();
  return decls;
}

}  // namespace m3p
