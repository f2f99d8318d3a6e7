#include "m3p/sim/params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/tolerant_xml.hpp"

namespace m3p {

namespace {

std::string RealText(double v) { return Format("%.17g", v); }

// Parsers accept exactly one value: the whole text, no trailing garbage.
bool ParseReal(const std::string& text, double* out) {
  const std::optional<double> v = ParseDouble(text);
  if (!v || !std::isfinite(*v)) return false;
  *out = *v;
  return true;
}

bool ParseInteger(const std::string& text, long long* out) {
  const std::optional<double> v = ParseDouble(text);  // accepts "1e3" as a count
  if (!v || !std::isfinite(*v) || std::floor(*v) != *v || std::abs(*v) > 9.0e15) return false;
  *out = static_cast<long long>(*v);
  return true;
}

bool ParseBool(const std::string& text, bool* out) {
  if (text == "true" || text == "yes" || text == "on" || text == "1") return *out = true, true;
  if (text == "false" || text == "no" || text == "off" || text == "0") return *out = false, true;
  return false;
}

ParamInfo Base(std::string name, ParamKind kind, std::string unit, double lo, double hi, std::string doc) {
  ParamInfo p;
  p.name = std::move(name);
  p.kind = kind;
  p.unit = std::move(unit);
  p.min = lo;
  p.max = hi;
  p.doc = std::move(doc);
  return p;
}

ParamInfo Real(std::string name, std::string unit, double lo, double hi, std::string doc,
               double& (*field)(PlannerConfig&)) {
  ParamInfo p = Base(std::move(name), ParamKind::kReal, std::move(unit), lo, hi, std::move(doc));
  p.get = [field](const PlannerConfig& c) { return RealText(field(const_cast<PlannerConfig&>(c))); };
  p.set = [field, lo, hi](PlannerConfig* c, const std::string& text) {
    double v = 0.0;
    if (!ParseReal(text, &v) || v < lo || v > hi) return false;
    field(*c) = v;
    return true;
  };
  return p;
}

template <typename Int>
ParamInfo Integer(std::string name, std::string unit, double lo, double hi, std::string doc,
                  Int& (*field)(PlannerConfig&)) {
  ParamInfo p = Base(std::move(name), ParamKind::kInt, std::move(unit), lo, hi, std::move(doc));
  p.get = [field](const PlannerConfig& c) { return std::to_string(field(const_cast<PlannerConfig&>(c))); };
  p.set = [field, lo, hi](PlannerConfig* c, const std::string& text) {
    long long v = 0;
    if (!ParseInteger(text, &v) || static_cast<double>(v) < lo || static_cast<double>(v) > hi) return false;
    field(*c) = static_cast<Int>(v);
    return true;
  };
  return p;
}

ParamInfo Int(std::string name, std::string unit, double lo, double hi, std::string doc,
              int& (*field)(PlannerConfig&)) {
  return Integer<int>(std::move(name), std::move(unit), lo, hi, std::move(doc), field);
}

ParamInfo Size(std::string name, std::string unit, double lo, double hi, std::string doc,
               std::size_t& (*field)(PlannerConfig&)) {
  return Integer<std::size_t>(std::move(name), std::move(unit), lo, hi, std::move(doc), field);
}

ParamInfo Bool(std::string name, std::string doc, bool& (*field)(PlannerConfig&)) {
  ParamInfo p = Base(std::move(name), ParamKind::kBool, "", 0, 1, std::move(doc));
  p.get = [field](const PlannerConfig& c) {
    return std::string(field(const_cast<PlannerConfig&>(c)) ? "true" : "false");
  };
  p.set = [field](PlannerConfig* c, const std::string& text) {
    bool v = false;
    if (!ParseBool(text, &v)) return false;
    field(*c) = v;
    return true;
  };
  return p;
}

ParamInfo Choice(std::string name, std::vector<std::string> choices, std::string doc,
                 std::string& (*field)(PlannerConfig&)) {
  ParamInfo p = Base(std::move(name), ParamKind::kChoice, "", 0, 0, std::move(doc));
  p.choices = choices;
  p.get = [field](const PlannerConfig& c) { return field(const_cast<PlannerConfig&>(c)); };
  p.set = [field, choices](PlannerConfig* c, const std::string& text) {
    if (std::find(choices.begin(), choices.end(), text) == choices.end()) return false;
    field(*c) = text;
    return true;
  };
  return p;
}

// A choice bound to an enum field: `names` lists (text, value) in the documented order.
template <typename E>
ParamInfo EnumChoice(std::string name, std::vector<std::pair<std::string, E>> names, std::string doc,
                     E& (*field)(PlannerConfig&)) {
  ParamInfo p = Base(std::move(name), ParamKind::kChoice, "", 0, 0, std::move(doc));
  for (const auto& [text, value] : names) p.choices.push_back(text);
  p.get = [field, names](const PlannerConfig& c) {
    const E v = field(const_cast<PlannerConfig&>(c));
    for (const auto& [text, value] : names)
      if (value == v) return text;
    return std::string("?");
  };
  p.set = [field, names](PlannerConfig* c, const std::string& text) {
    for (const auto& [t, value] : names)
      if (t == text) {
        field(*c) = value;
        return true;
      }
    return false;
  };
  return p;
}

using C = PlannerConfig;

std::vector<ParamInfo> MakeParams() {
  std::vector<ParamInfo> v;
  // --- The planner and its swappable steps ---
  v.push_back(Choice("planner", {"nbm3p", "random"},
                     "policy choice: nbm3p (Algorithms 5-6) or random (the paper's Remark 1 baseline)",
                     [](C& c) -> std::string& { return c.planner; }));
  v.push_back(Choice("belief", {"gmm", "particles"},
                     "the robot's belief: gmm (the mixture, Algorithms 1-2) or particles (the particle filter's "
                     "clusters are the modes; sim/particle_recovery.hpp)",
                     [](C& c) -> std::string& { return c.belief; }));
  v.push_back(Choice("post_process", PathPostProcessorNames(),
                     "path post-processing between RRT* and the controls (ceres: planning/ceres_smoother.hpp)",
                     [](C& c) -> std::string& { return c.path_post_processor; }));
  // --- The Ceres refinement (post_process = ceres; the maths in planning/ceres_smoother.hpp) ---
  v.push_back(Bool("ceres.shortcut_first", "refine the shortcut path (true) or the raw RRT* path (false)",
                   [](C& c) -> bool& { return c.ceres.shortcut_first; }));
  v.push_back(Real("ceres.spacing_m", "m", 0.01, 100, "densification: at most this far between optimised points",
                   [](C& c) -> double& { return c.ceres.spacing_m; }));
  v.push_back(Real("ceres.w_smooth", "m", 0, 1e9, "weight of the bending energy (second differences)",
                   [](C& c) -> double& { return c.ceres.w_smooth; }));
  v.push_back(Real("ceres.w_length", "", 0, 1e9, "weight of the elastic-band length",
                   [](C& c) -> double& { return c.ceres.w_length; }));
  v.push_back(Real("ceres.w_clearance", "1/m^2", 0, 1e9, "weight of the clearance shortfall below the target",
                   [](C& c) -> double& { return c.ceres.w_clearance; }));
  v.push_back(Real("ceres.clearance_margin_m", "m", 0, 10, "clearance target = validity radius + this margin",
                   [](C& c) -> double& { return c.ceres.clearance_margin_m; }));
  v.push_back(Real("ceres.w_curvature", "m", 0, 1e9, "weight of the curvature above the bound",
                   [](C& c) -> double& { return c.ceres.w_curvature; }));
  v.push_back(Real("ceres.max_curvature_per_m", "1/m", 1e-6, 1e6,
                   "curvature bound (omega_max / v_max keeps full speed)",
                   [](C& c) -> double& { return c.ceres.max_curvature_per_m; }));
  v.push_back(Real("ceres.w_original", "1/m^2", 0, 1e9, "weight of the distance to the densified input path",
                   [](C& c) -> double& { return c.ceres.w_original; }));
  v.push_back(Real("ceres.keep_start_heading_max_rad", "rad", 0, kPi,
                   "keep the start heading when the first leg leaves within this of it",
                   [](C& c) -> double& { return c.ceres.keep_start_heading_max_rad; }));
  v.push_back(Int("ceres.max_iterations", "", 0, 100000, "Levenberg-Marquardt iteration bound",
                  [](C& c) -> int& { return c.ceres.max_iterations; }));
  v.push_back(Real("ceres.field_resolution_m", "m", 0.01, 10, "grid spacing of the sampled clearance field",
                   [](C& c) -> double& { return c.ceres.field_resolution_m; }));
  // --- Gaussian mixture (eq. 1-3, Algorithm 2) ---
  v.push_back(Real("gmm.delta_w", "", 0, 1, "modes below this normalised weight are removed",
                   [](C& c) -> double& { return c.gmm.delta_w; }));
  v.push_back(Real("gmm.gamma_rate", "", 0, 1e6, "c of Algorithm 2's gamma = exp(-c alpha beta)",
                   [](C& c) -> double& { return c.gmm.gamma_rate; }));
  v.push_back(Real("gmm.merge_distance_m", "m", 0, 100, "merge modes whose positions are closer than this ...",
                   [](C& c) -> double& { return c.gmm.merge_distance_m; }));
  v.push_back(Real("gmm.merge_angle_rad", "rad", 0, kPi, "... and whose headings differ by less than this",
                   [](C& c) -> double& { return c.gmm.merge_angle_rad; }));
  v.push_back(Size("gmm.parallel_grain", "modes", 1, 1e9, "modes per task when updating in parallel",
                   [](C& c) -> std::size_t& { return c.gmm.parallel_grain; }));
  v.push_back(EnumChoice<PruneRule>(
      "gmm.prune_rule",
      {{"unexplained", PruneRule::kUnexplained}, {"negligible", PruneRule::kNegligible}, {"paper", PruneRule::kPaper}},
      "unexplained: as negligible, and only modes that have failed to explain a measurement (or are below "
      "prune_strong_relative); negligible: remove "
      "light modes only while their total stays within the mass budget (never equally likely ones); paper: every "
      "mode below delta_w",
      [](C& c) -> PruneRule& { return c.gmm.prune_rule; }));
  v.push_back(Real("gmm.prune_relative", "", 0, 1,
                   "negligible: a removed mode is also lighter than this x the heaviest",
                   [](C& c) -> double& { return c.gmm.prune_relative; }));
  v.push_back(Real("gmm.prune_mass_budget", "", 0, 1, "negligible: the removed modes together weigh at most this",
                   [](C& c) -> double& { return c.gmm.prune_mass_budget; }));
  v.push_back(Real("gmm.prune_strong_relative", "", 0, 1,
                   "unexplained: a mode lighter than this x the heaviest may go although it explained everything",
                   [](C& c) -> double& { return c.gmm.prune_strong_relative; }));
  v.push_back(EnumChoice<ImpossibleRule>(
      "gmm.impossible_rule",
      {{"robot_disk", ImpossibleRule::kRobotDisk}, {"mean_in_obstacle", ImpossibleRule::kMeanInObstacle}},
      "a mode is impossible when the robot disk at its mean (shrunk by its uncertainty) collides, or only when the "
      "mean is inside an obstacle",
      [](C& c) -> ImpossibleRule& { return c.gmm.impossible_rule; }));
  v.push_back(Real("gmm.impossible_margin_sigmas", "", 0, 100, "robot_disk: shrink the disk by this many sigma_p ...",
                   [](C& c) -> double& { return c.gmm.impossible_margin_sigmas; }));
  v.push_back(Real("gmm.impossible_min_margin_m", "m", 0, 10, "... and at least this much",
                   [](C& c) -> double& { return c.gmm.impossible_min_margin_m; }));
  // --- Measurement update and data association ---
  v.push_back(Real("measurement.gate_mahalanobis_sq", "", 0, 1e9, "association gate on D^2 (chi2 2 dof 0.9999)",
                   [](C& c) -> double& { return c.gmm.measurement.gate_mahalanobis_sq; }));
  v.push_back(Real("measurement.unmatched_mahalanobis_sq", "", 0, 1e9,
                   "D^2 charged per unexplained measurement (chi2 2 dof 0.999)",
                   [](C& c) -> double& { return c.gmm.measurement.unmatched_mahalanobis_sq; }));
  v.push_back(Real("measurement.margin_sigmas", "", 0, 100, "visibility margin in standard deviations of a mode",
                   [](C& c) -> double& { return c.gmm.measurement.margin_sigmas; }));
  v.push_back(Real("measurement.margin_min_m", "m", 0, 10, "smallest position margin",
                   [](C& c) -> double& { return c.gmm.measurement.margin_min_m; }));
  v.push_back(Real("measurement.margin_max_m", "m", 0, 10, "largest position margin",
                   [](C& c) -> double& { return c.gmm.measurement.margin_max_m; }));
  v.push_back(Real("measurement.margin_min_rad", "rad", 0, kPi, "smallest heading margin",
                   [](C& c) -> double& { return c.gmm.measurement.margin_min_rad; }));
  v.push_back(Int("measurement.iterations", "", 1, 100, "EKF update iterations (> 1: iterated EKF)",
                  [](C& c) -> int& { return c.gmm.measurement.iterations; }));
  // --- Algorithm 1 ---
  v.push_back(Real("initial_belief.spacing_m", "m", 0.05, 100, "lattice spacing in x and y",
                   [](C& c) -> double& { return c.initial_belief.spacing_m; }));
  v.push_back(Real("initial_belief.heading_step_rad", "rad", 0.01, 2 * kPi, "lattice spacing in heading",
                   [](C& c) -> double& { return c.initial_belief.heading_step_rad; }));
  v.push_back(Real("initial_belief.sigma_position_m", "m", 1e-4, 100, "Sigma_0 position standard deviation",
                   [](C& c) -> double& { return c.initial_belief.sigma_position_m; }));
  v.push_back(Real("initial_belief.sigma_heading_rad", "rad", 1e-4, 2 * kPi, "Sigma_0 heading standard deviation",
                   [](C& c) -> double& { return c.initial_belief.sigma_heading_rad; }));
  v.push_back(Real("initial_belief.prefilter_log_ratio", "", 0, 1e9,
                   "drop samples whose log-likelihood is this far below the best",
                   [](C& c) -> double& { return c.initial_belief.prefilter_log_ratio; }));
  v.push_back(Real("initial_belief.relative_delta_w", "", 0, 1,
                   "while thousands of modes remain, prune below this fraction of the heaviest",
                   [](C& c) -> double& { return c.initial_belief.relative_delta_w; }));
  v.push_back(Int("initial_belief.iekf_iterations", "", 1, 100, "iterated-EKF iterations inside Algorithm 1",
                  [](C& c) -> int& { return c.initial_belief.iekf_iterations; }));
  v.push_back(Int("initial_belief.max_iterations", "observations", 1, 10000, "observations Algorithm 1 may use",
                  [](C& c) -> int& { return c.initial_belief.max_iterations; }));
  v.push_back(Int("initial_belief.stable_iterations", "observations", 1, 10000,
                  "converged = the same mode count this many observations in a row",
                  [](C& c) -> int& { return c.initial_belief.stable_iterations; }));
  // --- Roadmap nodes and the uniqueness graph (Algorithm 4) ---
  // Bounded by memory (limits.hpp): the uniqueness graph may join every pair of nodes.
  v.push_back(Int("roadmap.count", "nodes", 1, 5000, "roadmap nodes sampled for the uniqueness graph (and FIRM)",
                  [](C& c) -> int& { return c.roadmap.count; }));
  v.push_back(Real("roadmap.clearance_m", "m", 0, 10, "extra clearance of a roadmap node beyond the robot radius",
                   [](C& c) -> double& { return c.roadmap.clearance_m; }));
  v.push_back(Real("uniqueness.min_separation_m", "m", 0, 1e6,
                   "join only uniqueness-graph nodes farther apart than this (authors: 2 x range)",
                   [](C& c) -> double& { return c.uniqueness.min_separation_m; }));
  v.push_back(Real("targets.neighbourhood_radius_m", "m", 0, 1e6, "R of Algorithm 4",
                   [](C& c) -> double& { return c.nbm3p.targets.neighbourhood_radius_m; }));
  v.push_back(Real("targets.min_target_distance_m", "m", 0, 1e6, "targets closer to the mode than this are skipped",
                   [](C& c) -> double& { return c.nbm3p.targets.min_target_distance_m; }));
  v.push_back(Int("targets.min_visible_landmarks", "landmarks", 0, 1000, "targets must see at least this many",
                  [](C& c) -> int& { return c.nbm3p.targets.min_visible_landmarks; }));
  // --- RRT* ---
  v.push_back(Int("rrt.iterations", "", 1, 10000000, "RRT* iteration budget (deterministic termination)",
                  [](C& c) -> int& { return c.nbm3p.rrt.iterations; }));
  v.push_back(Real("rrt.range_m", "m", 0, 1e6, "maximum motion length (0: OMPL's default)",
                   [](C& c) -> double& { return c.nbm3p.rrt.range_m; }));
  v.push_back(Real("rrt.goal_bias", "", 0, 1, "goal bias", [](C& c) -> double& { return c.nbm3p.rrt.goal_bias; }));
  v.push_back(Real("rrt.rewire_factor", "", 0, 100, "RRT* rewire factor",
                   [](C& c) -> double& { return c.nbm3p.rrt.rewire_factor; }));
  v.push_back(Real("rrt.heading_weight", "", 0, 100, "weight of the SO(2) part of the SE(2) metric",
                   [](C& c) -> double& { return c.nbm3p.rrt.heading_weight; }));
  v.push_back(Real("rrt.goal_tolerance", "", 0, 100, "SE(2) distance at which the goal counts as reached",
                   [](C& c) -> double& { return c.nbm3p.rrt.goal_tolerance; }));
  v.push_back(Real("rrt.clearance_m", "m", 0, 10, "inflation of the robot radius for planning",
                   [](C& c) -> double& { return c.nbm3p.rrt.clearance_m; }));
  v.push_back(Real("rrt.escape_radius_m", "m", 0, 100, "near the start only the bare radius must be free",
                   [](C& c) -> double& { return c.nbm3p.rrt.escape_radius_m; }));
  v.push_back(Int("rrt.attempts", "", 1, 20, "RRT* runs on failure (each with twice the iterations)",
                  [](C& c) -> int& { return c.nbm3p.rrt.attempts; }));
  v.push_back(Int("nbm3p.candidates_per_mode", "", 1, 64,
                  "RRT* candidates per mode, each from its own stream (1: the paper's one per mode)",
                  [](C& c) -> int& { return c.nbm3p.candidates_per_mode; }));
  v.push_back(Choice("rrt.backend", {"ompl", "native"},
                     "RRT* implementation: OMPL's RRTstar, or m3p's own (the same algorithm, several times faster)",
                     [](C& c) -> std::string& { return c.nbm3p.rrt.backend; }));
  v.push_back(Bool("nbm3p.align_final_heading", "turn to the target node's heading at the end of a policy",
                   [](C& c) -> bool& { return c.nbm3p.align_final_heading; }));
  // --- Targets, candidates and the choice (Algorithms 4 and 5; robustness rules) ---
  v.push_back(EnumChoice<TargetRule>(
      "nbm3p.target_rule",
      {{"distinguishing", TargetRule::kDistinguishing}, {"uniqueness_graph", TargetRule::kUniquenessGraph}},
      "distinguishing: the node that tells the most mode weight apart (planning/distinguishing_targets.hpp); "
      "uniqueness_graph: Algorithm 4",
      [](C& c) -> TargetRule& { return c.nbm3p.target_rule; }));
  v.push_back(Real("distinguish.range_tolerance_m", "m", 0, 100, "same-ID landmarks closer in range look alike ...",
                   [](C& c) -> double& { return c.nbm3p.distinguish.range_tolerance_m; }));
  v.push_back(Real("distinguish.bearing_tolerance_rad", "rad", 0, kPi, "... and in bearing",
                   [](C& c) -> double& { return c.nbm3p.distinguish.bearing_tolerance_rad; }));
  v.push_back(Int("distinguish.max_view_comparisons", "", 1, 1000000000,
                  "view comparisons per target ranking (nodes ranked per mode shrink with the mode count)",
                  [](C& c) -> int& { return c.nbm3p.distinguish.max_view_comparisons; }));
  v.push_back(Real("distinguish.max_replay_error_m", "m", 0, 1e6,
                   "indistinguishable test: some node within this replay error must have been compared",
                   [](C& c) -> double& { return c.nbm3p.distinguish.max_replay_error_m; }));
  v.push_back(EnumChoice<PolicySelection>(
      "nbm3p.selection",
      {{"chance_constrained", PolicySelection::kChanceConstrained}, {"paper", PolicySelection::kPaper}},
      "chance_constrained: the most informative policy whose collision risk is within max_collision_risk; paper: "
      "Algorithm 5, sum of w x (gain - c_fail / k)",
      [](C& c) -> PolicySelection& { return c.nbm3p.selection; }));
  v.push_back(EnumChoice<InformationMeasure>(
      "nbm3p.information",
      {{"modes_then_entropy", InformationMeasure::kModeCountThenEntropy},
       {"modes", InformationMeasure::kModeCount},
       {"entropy", InformationMeasure::kWeightEntropy}},
      "what a rollout counts: modes removed (ties broken by the drop of the weights' entropy), modes only, or the "
      "entropy drop",
      [](C& c) -> InformationMeasure& { return c.nbm3p.information; }));
  v.push_back(Real("nbm3p.max_collision_risk", "", 0, 1,
                   "chance_constrained: largest weight of hypotheses whose own robot may collide",
                   [](C& c) -> double& { return c.nbm3p.max_collision_risk; }));
  v.push_back(Int("nbm3p.targets_per_mode", "targets", 1, 1000, "candidates per mode: its best targets",
                  [](C& c) -> int& { return c.nbm3p.targets_per_mode; }));
  v.push_back(Bool("nbm3p.skip_visited_targets", "do not send a mode again to a target it reached without progress",
                   [](C& c) -> bool& { return c.nbm3p.skip_visited_targets; }));
  v.push_back(Int("nbm3p.max_candidate_modes", "modes", 0, 1000000,
                  "plan candidates from at most this many (heaviest, spread-out) modes (0: all)",
                  [](C& c) -> int& { return c.nbm3p.max_candidate_modes; }));
  v.push_back(Real("nbm3p.candidate_spacing_m", "m", 0, 1e6, "candidate source modes at least this far apart ...",
                   [](C& c) -> double& { return c.nbm3p.candidate_spacing_m; }));
  v.push_back(Real("nbm3p.candidate_spacing_rad", "rad", 0, kPi, "... or this far apart in heading",
                   [](C& c) -> double& { return c.nbm3p.candidate_spacing_rad; }));
  // --- Controls from a path (planning/controls.hpp, planning/path_tracking.hpp) ---
  v.push_back(Choice("controls", ControlsKindNames(),
                     "turn_and_drive, track (continuous controls), or auto: track when post_process is ceres",
                     [](C& c) -> std::string& { return c.nbm3p.controls; }));
  v.push_back(Real("tracking.corner_turn_rad", "rad", 0.01, kPi, "vertices turning more are corners: turn in place",
                   [](C& c) -> double& { return c.nbm3p.tracking.corner_turn_rad; }));
  v.push_back(Real("tracking.max_fillet_tangent_m", "m", 0, 100, "a fillet starts at most this far before its vertex",
                   [](C& c) -> double& { return c.nbm3p.tracking.max_fillet_tangent_m; }));
  v.push_back(Real("tracking.turn_in_place_above_rad", "rad", 0, kPi,
                   "heading error at a stretch's start above which the robot turns in place first",
                   [](C& c) -> double& { return c.nbm3p.tracking.turn_in_place_above_rad; }));
  v.push_back(Real("tracking.heading_gain_per_m", "1/m", 0, 1e3, "k_theta of the path-following law",
                   [](C& c) -> double& { return c.nbm3p.tracking.heading_gain_per_m; }));
  v.push_back(Real("tracking.lateral_gain_per_m2", "1/m^2", 0, 1e3, "k_d of the path-following law",
                   [](C& c) -> double& { return c.nbm3p.tracking.lateral_gain_per_m2; }));
  v.push_back(Real("tracking.end_tolerance_m", "m", 1e-6, 10,
                   "noise-free end error above which a straight correction is added",
                   [](C& c) -> double& { return c.nbm3p.tracking.end_tolerance_m; }));
  // --- Algorithm 6 ---
  v.push_back(Real("rollout.c_fail", "", 0, 1e300, "collision penalty of Algorithm 6 (charged c_fail / k)",
                   [](C& c) -> double& { return c.nbm3p.rollout.c_fail; }));
  v.push_back(Int("rollout.max_steps", "steps", 0, 10000000, "rollout horizon (0: the whole policy)",
                  [](C& c) -> int& { return c.nbm3p.rollout.max_steps; }));
  v.push_back(
      Choice("rollout.model", {"exact", "fast"},
             "exact: every mode's filter per (policy, hypothesis); fast: observation agreement classes per "
             "policy, modes^2 instead of modes^3, with collision_model paper or avoidable (planning/rollout.hpp)",
             [](C& c) -> std::string& { return c.nbm3p.rollout.model; }));
  v.push_back(Real("rollout.agreement_sigmas", "", 0, 1e3,
                   "fast model: observations agree within this many sensor sigmas in range and bearing",
                   [](C& c) -> double& { return c.nbm3p.rollout.agreement_sigmas; }));
  v.push_back(EnumChoice<CollisionModel>(
      "rollout.collision_model",
      {{"avoidable", CollisionModel::kAvoidable},
       {"paper", CollisionModel::kPaper},
       {"hypothesis", CollisionModel::kHypothesis}},
      "avoidable: stop where the receding horizon replans, charge only collisions it could not avoid; paper: any "
      "mode collides -> -c_fail / k; hypothesis: only the hypothesised robot collides, other modes driven into "
      "obstacles are removed",
      [](C& c) -> CollisionModel& { return c.nbm3p.rollout.collision_model; }));
  // --- Information first (planning/exploration.hpp) ---
  v.push_back(Int("exploration.max_planning_modes", "modes", 1, 1000000000,
                  "NBM3P plans for beliefs of at most this many modes; larger ones explore first",
                  [](C& c) -> int& { return c.exploration.max_planning_modes; }));
  v.push_back(Real("exploration.max_collision_risk", "", 0, 1,
                   "largest weight of modes an exploratory motion may drive into an obstacle",
                   [](C& c) -> double& { return c.exploration.max_collision_risk; }));
  v.push_back(Real("exploration.max_drive_m", "m", 0.25, 1000,
                   "longest drive of an exploratory primitive (0.25, 0.5, 1 m, then doubling up to this)",
                   [](C& c) -> double& { return c.exploration.max_drive_m; }));
  v.push_back(Real("exploration.clearance_m", "m", 0, 10, "extra clearance when a mode's exploratory path is checked",
                   [](C& c) -> double& { return c.exploration.clearance_m; }));
  v.push_back(Real("exploration.constraint_margin_m", "m", 0, 10,
                   "while exploring, remove modes whose robot disk, shrunk by this, collides",
                   [](C& c) -> double& { return c.exploration.constraint_margin_m; }));
  v.push_back(Real("exploration.info_tolerance", "", 0, 1,
                   "primitives within this fraction of the most informative count as equally informative",
                   [](C& c) -> double& { return c.exploration.info_tolerance; }));
  v.push_back(Int("exploration.max_motions", "motions", 0, 1000000, "exploratory motions per recovery at most",
                  [](C& c) -> int& { return c.exploration.max_motions; }));
  v.push_back(Int("exploration.max_uninformative_motions", "motions", 0, 1000000,
                  "... and at most this many in a row that are expected to learn nothing",
                  [](C& c) -> int& { return c.exploration.max_uninformative_motions; }));
  // --- Receding horizon (Algorithm 3) ---
  v.push_back(Int("execution.max_steps", "steps", 1, 100000000, "step limit of a recovery",
                  [](C& c) -> int& { return c.execution.max_steps; }));
  v.push_back(Int("execution.lookahead_steps", "steps", 0, 100000, "foresee mode collisions this many steps ahead",
                  [](C& c) -> int& { return c.execution.lookahead_steps; }));
  v.push_back(Int("execution.min_steps_between_lookahead_replans", "steps", 0, 100000,
                  "replan for a foreseen collision at most this often",
                  [](C& c) -> int& { return c.execution.min_steps_between_lookahead_replans; }));
  v.push_back(Bool("execution.remove_impossible_modes", "drop impossible modes (gmm.impossible_rule)",
                   [](C& c) -> bool& { return c.execution.remove_impossible_modes; }));
  v.push_back(Bool("execution.bump_sensing",
                   "the robot has a bumper: a step into an obstacle is not made and the bump is a measurement "
                   "(false: a collision ends the recovery)",
                   [](C& c) -> bool& { return c.execution.bump_sensing; }));
  v.push_back(Real("execution.bump_tolerance_sigmas", "", 0, 100,
                   "a mode explains a bump when its predicted disk, grown by this many position sigmas, touches",
                   [](C& c) -> double& { return c.execution.bump_tolerance_sigmas; }));
  v.push_back(Real("execution.bump_tolerance_min_m", "m", 0, 10, "... grown by at least this much",
                   [](C& c) -> double& { return c.execution.bump_tolerance_min_m; }));
  v.push_back(Bool("execution.bump_contact_update",
                   "a bump also updates each kept mode with its distance to contact (an EKF update)",
                   [](C& c) -> bool& { return c.execution.bump_contact_update; }));
  v.push_back(Bool("execution.lookahead_skips_accepted_modes",
                   "the look-ahead lets be the modes whose collision the chosen policy's risk accepted",
                   [](C& c) -> bool& { return c.execution.lookahead_skips_accepted_modes; }));
  v.push_back(Int("execution.replan_every_change_up_to_modes", "modes", 0, 1000000000,
                  "replan on every change of the mode count up to this many modes (the paper: always) ...",
                  [](C& c) -> int& { return c.execution.replan_every_change_up_to_modes; }));
  v.push_back(Real("execution.replan_drop_fraction", "", 0, 1,
                   "... above it, once the count fell below this fraction of the count at the last replan",
                   [](C& c) -> double& { return c.execution.replan_drop_fraction; }));
  v.push_back(Int("execution.fallback_targets_per_mode", "targets", 0, 1000,
                  "nothing informative within the risk bound: plan again once with this many targets per mode",
                  [](C& c) -> int& { return c.execution.fallback_targets_per_mode; }));
  v.push_back(Int("execution.max_replans", "", 0, 100000000,
                  "compute budget: planning decisions per recovery (0: none); then compute_budget",
                  [](C& c) -> int& { return c.execution.max_replans; }));
  v.push_back(Real("execution.max_planning_s", "s", 0, 1e9,
                   "compute budget: planning compute per recovery (0: none; wall-clock, not seed-determined)",
                   [](C& c) -> double& { return c.execution.max_planning_s; }));
  v.push_back(Real("execution.correct_position_m", "m", 0, 1e6, "correct = surviving mode this close to the truth",
                   [](C& c) -> double& { return c.execution.correct_position_m; }));
  v.push_back(Real("execution.correct_heading_rad", "rad", 0, kPi, "... and within this heading error",
                   [](C& c) -> double& { return c.execution.correct_heading_rad; }));
  // --- Lost detection ---
  v.push_back(Int("lost_detector.window", "steps", 1, 100000, "innovation window",
                  [](C& c) -> int& { return c.lost_detector.window; }));
  v.push_back(Real("lost_detector.false_alarm_probability", "", 1e-300, 1, "false alarm probability per window",
                   [](C& c) -> double& { return c.lost_detector.false_alarm_probability; }));
  v.push_back(Real("lost_detector.unmatched_mahalanobis_sq", "", 0, 1e9, "statistic per unexplained measurement",
                   [](C& c) -> double& { return c.lost_detector.unmatched_mahalanobis_sq; }));
  // --- The particle-filter baseline (belief = particles, and the shadow filter) ---
  v.push_back(
      Bool("shadow_pf.enabled",
           "run the particle filter beside the belief on the same controls and observations (record: shadow_pf)",
           [](C& c) -> bool& { return c.shadow_pf.enabled; }));
  v.push_back(Size("pf.initial_particles", "particles", 1, 1e8, "particles of the global initialisation (about)",
                   [](C& c) -> std::size_t& { return c.particle_filter.initial_particles; }));
  v.push_back(Bool("pf.lattice_initialization", "initialise on a shifted lattice (false: independent draws)",
                   [](C& c) -> bool& { return c.particle_filter.lattice_initialization; }));
  v.push_back(Size("pf.particles_min", "particles", 1, 1e8, "KLD-sampling's lower clamp (the particle budget)",
                   [](C& c) -> std::size_t& { return c.particle_filter.min_particles; }));
  v.push_back(Size("pf.particles_max", "particles", 1, 1e8, "KLD-sampling's upper clamp",
                   [](C& c) -> std::size_t& { return c.particle_filter.max_particles; }));
  v.push_back(Size("pf.block_size", "particles", 1, 1e8, "particles per random stream and parallel task",
                   [](C& c) -> std::size_t& { return c.particle_filter.block_size; }));
  v.push_back(Real("pf.resample_ess_fraction", "", 1e-9, 1, "resample when N_eff falls below this fraction of N",
                   [](C& c) -> double& { return c.particle_filter.resample_ess_fraction; }));
  v.push_back(Bool("pf.kld_sampling", "adapt the particle count by Fox's KLD bound",
                   [](C& c) -> bool& { return c.particle_filter.kld_sampling; }));
  v.push_back(Real("pf.kld_epsilon", "", 1e-6, 10, "KLD bound's epsilon (AMCL pf_err)",
                   [](C& c) -> double& { return c.particle_filter.kld_epsilon; }));
  v.push_back(Real("pf.kld_confidence", "", 1e-6, 1 - 1e-12, "KLD bound's 1 - delta; z = its normal quantile",
                   [](C& c) -> double& { return c.particle_filter.kld_confidence; }));
  v.push_back(Real("pf.bin_size_m", "m", 1e-3, 100, "KLD and cluster bins in x and y",
                   [](C& c) -> double& { return c.particle_filter.bin_size_m; }));
  v.push_back(Real("pf.bin_heading_rad", "rad", 1e-3, 2 * kPi, "KLD and cluster bins in heading",
                   [](C& c) -> double& { return c.particle_filter.bin_heading_rad; }));
  v.push_back(Bool("pf.augmented", "augmented MCL's random injection",
                   [](C& c) -> bool& { return c.particle_filter.augmented; }));
  v.push_back(Real("pf.alpha_slow", "", 1e-9, 1, "w_slow's smoothing rate",
                   [](C& c) -> double& { return c.particle_filter.alpha_slow; }));
  v.push_back(Real("pf.alpha_fast", "", 1e-9, 1, "w_fast's smoothing rate",
                   [](C& c) -> double& { return c.particle_filter.alpha_fast; }));
  v.push_back(Real("pf.min_injection_fraction", "", 0, 0.999999, "inject only above this fraction (0: Thrun's rule)",
                   [](C& c) -> double& { return c.particle_filter.min_injection_fraction; }));
  v.push_back(Real("pf.initial_kernel_m", "m", 0, 100, "likelihood kernel of a globally drawn particle (position)",
                   [](C& c) -> double& { return c.particle_filter.initial_kernel.sigma_m; }));
  v.push_back(Real("pf.initial_kernel_rad", "rad", 0, 2 * kPi, "... (heading)",
                   [](C& c) -> double& { return c.particle_filter.initial_kernel.sigma_rad; }));
  v.push_back(Real("pf.kernel_decay", "", 1e-6, 0.999999, "kernel shrink factor per resampling generation",
                   [](C& c) -> double& { return c.particle_filter.kernel_decay; }));
  v.push_back(Real("pf.kernel_m", "m", 0, 100, "the kernels' floor (position; 0: point particles)",
                   [](C& c) -> double& { return c.particle_filter.kernel.sigma_m; }));
  v.push_back(Real("pf.kernel_rad", "rad", 0, 2 * kPi, "the kernels' floor (heading)",
                   [](C& c) -> double& { return c.particle_filter.kernel.sigma_rad; }));
  v.push_back(Bool("pf.roughen", "jitter resampled copies by their kernel",
                   [](C& c) -> bool& { return c.particle_filter.roughen; }));
  v.push_back(Real("pf.roughening_scale", "", 0, 100, "jitter at the floor = this x the floor kernel",
                   [](C& c) -> double& { return c.particle_filter.roughening_scale; }));
  v.push_back(Real("pf.min_cluster_weight", "", 0, 0.999999, "lighter clusters are not hypotheses (modes)",
                   [](C& c) -> double& { return c.particle_filter.min_cluster_weight; }));
  v.push_back(Real("pf.converged_radius_m", "m", 1e-6, 1e6, "converged: every hypothesis particle this close ...",
                   [](C& c) -> double& { return c.particle_filter.converged_radius_m; }));
  v.push_back(Real("pf.converged_heading_rad", "rad", 1e-6, kPi, "... and within this heading of their mean",
                   [](C& c) -> double& { return c.particle_filter.converged_heading_rad; }));
  // --- FIRM (the full mission) ---
  v.push_back(Int("firm.min_nodes", "nodes", 1, 100000, "sampled roadmap nodes at least",
                  [](C& c) -> int& { return c.firm.min_nodes; }));
  // Bounded so that any roadmap a mission builds fits a roadmap file (limits.hpp).
  v.push_back(Int("firm.max_nodes", "nodes", 1, 5000, "grow the roadmap up to this many nodes ...",
                  [](C& c) -> int& { return c.firm.max_nodes; }));
  v.push_back(Int("firm.node_batch", "nodes", 1, 100000, "... this many at a time",
                  [](C& c) -> int& { return c.firm.node_batch; }));
  v.push_back(Real("firm.connection_radius_m", "m", 0, 1e6, "connect nodes closer than this ...",
                   [](C& c) -> double& { return c.firm.connection_radius_m; }));
  v.push_back(Int("firm.max_neighbours", "", 1, 100, "... at most this many nearest ones per node",
                  [](C& c) -> int& { return c.firm.max_neighbours; }));
  v.push_back(Int("firm.monte_carlo_runs", "", 1, 100000, "closed-loop simulations per edge",
                  [](C& c) -> int& { return c.firm.monte_carlo_runs; }));
  v.push_back(Real("firm.failure_cost", "", 0, 1e300, "cost-to-go of failure in dynamic programming",
                   [](C& c) -> double& { return c.firm.failure_cost; }));
  v.push_back(Int("firm.stabilizer_step_limit", "steps", 0, 1000000, "steps allowed in a node stabilizer",
                  [](C& c) -> int& { return c.firm.stabilizer_step_limit; }));
  v.push_back(EnumChoice<FirmParams::TimeoutPolicy>(
      "firm.stabilizer_timeout",
      {{"continue", FirmParams::TimeoutPolicy::kContinue}, {"fail", FirmParams::TimeoutPolicy::kFail}},
      "an edge whose belief misses the funnel by its step limit: the policy goes on from the node (and DP prices "
      "it so), or the mission ends edge_failed (DP's terminal failure)",
      [](C& c) -> FirmParams::TimeoutPolicy& { return c.firm.stabilizer_timeout; }));
  v.push_back(Int("mission.max_steps", "steps", 1, 100000000, "the whole mission's step limit",
                  [](C& c) -> int& { return c.mission.max_steps; }));
  v.push_back(Int("mission.default_kidnap_step", "steps", 0, 100000000,
                  "kidnap after this many steps when the scenario sets no trigger",
                  [](C& c) -> int& { return c.mission.default_kidnap_step; }));
  v.push_back(Bool("mission.kidnap", "kidnap the robot on the way (false: a plain FIRM run)",
                   [](C& c) -> bool& { return c.mission.kidnap; }));
  return v;
}

std::vector<PlannerPreset> MakePresets() {
  return {
      {"nbm3p", "NBM3P with m3p's defaults (profiles/ALGORITHMS.md)", {}},
      {"random",
       "the paper's Remark 1 baseline: NBM3P's targets and candidates, the policy drawn at random",
       {{"planner", "random"}}},
      {"pf",
       "NBM3P on the particle filter: its clusters are the modes (issue 7's baseline belief)",
       {{"belief", "particles"}}},
      {"pf-random", "the random policy on the particle filter", {{"planner", "random"}, {"belief", "particles"}}},
      {"nbm3p_bump",
       "NBM3P on a robot with a bumper: a bump is a measurement, not the end (execution.bump_sensing), "
       "exploratory drives up to 4 m, and up to 3 uninformative ones in a row",
       {{"execution.bump_sensing", "true"},
        {"exploration.max_drive_m", "4"},
        {"exploration.max_uninformative_motions", "3"}}},
      {"random_bump",
       "the random policy on a robot with a bumper",
       {{"planner", "random"},
        {"execution.bump_sensing", "true"},
        {"exploration.max_drive_m", "4"},
        {"exploration.max_uninformative_motions", "3"}}},
      {"nbm3p_ceres",
       "NBM3P with every candidate path refined by Ceres and followed with continuous (tracking) controls",
       {{"post_process", "ceres"}}},
      {"nbm3p_paper",
       "NBM3P with the paper's rules as printed (documented fixes only): Algorithm 1's and 2's delta_w prune, "
       "Algorithm 4's targets, Algorithm 5's score with Algorithm 6's c_fail / k, every mode under the "
       "look-ahead, no exploration, no fallbacks, no budget",
       {{"gmm.prune_rule", "paper"},
        {"gmm.impossible_rule", "mean_in_obstacle"},
        {"nbm3p.target_rule", "uniqueness_graph"},
        {"nbm3p.selection", "paper"},
        {"nbm3p.information", "modes"},
        {"rollout.collision_model", "paper"},
        {"nbm3p.skip_visited_targets", "false"},
        {"nbm3p.max_candidate_modes", "0"},
        {"exploration.max_planning_modes", "1000000000"},
        {"execution.lookahead_skips_accepted_modes", "false"},
        {"execution.fallback_targets_per_mode", "0"},
        {"execution.replan_every_change_up_to_modes", "1000000000"},
        {"execution.max_replans", "0"}}},
  };
}

// Levenshtein distance, for "did you mean" suggestions.
std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string Suggest(std::string_view name) {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const ParamInfo& p : PlannerParams()) {
    std::size_t d = EditDistance(name, p.name);
    // A known suffix ("c_fail" for "rollout.c_fail") is as good as a near miss.
    const std::size_t dot = p.name.rfind('.');
    if (dot != std::string::npos && p.name.substr(dot + 1) == name) d = 0;
    scored.emplace_back(d, p.name);
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  for (std::size_t i = 0; i < scored.size() && i < 3 && scored[i].first <= std::max<std::size_t>(3, name.size() / 3);
       ++i)
    out += (out.empty() ? "" : ", ") + scored[i].second;
  return out.empty() ? std::string() : " (did you mean " + out + "?)";
}

}  // namespace

std::string ParamInfo::Expected() const {
  const std::string u = unit.empty() ? std::string() : " [" + unit + "]";
  switch (kind) {
    case ParamKind::kReal:
      return Format("a number in [%g, %g]", min, max) + u;
    case ParamKind::kInt:
      return Format("an integer in [%.0f, %.0f]", min, max) + u;
    case ParamKind::kBool:
      return "true or false";
    case ParamKind::kChoice: {
      std::string s = "one of ";
      for (std::size_t i = 0; i < choices.size(); ++i) s += (i ? ", " : "") + choices[i];
      return s;
    }
  }
  return "a value";
}

const std::vector<ParamInfo>& PlannerParams() {
  static const std::vector<ParamInfo> params = MakeParams();
  return params;
}

const ParamInfo* FindPlannerParam(std::string_view name) {
  for (const ParamInfo& p : PlannerParams())
    if (p.name == name) return &p;
  return nullptr;
}

void SetPlannerParam(PlannerConfig* config, const std::string& name, const std::string& value,
                     const std::string& source, const std::string& field) {
  const std::string where = field.empty() ? name : field;
  const ParamInfo* p = FindPlannerParam(name);
  if (!p)
    throw InputError(source, where,
                     "unknown planner parameter '" + name + "'" + Suggest(name) + " (m3p params lists them all)");
  if (!p->set(config, value)) throw InputError(source, where, "expected " + p->Expected() + ", got '" + value + "'");
}

std::vector<std::pair<std::string, std::string>> DescribeConfig(const PlannerConfig& config) {
  std::vector<std::pair<std::string, std::string>> out;
  out.reserve(PlannerParams().size());
  for (const ParamInfo& p : PlannerParams()) out.emplace_back(p.name, p.get(config));
  return out;
}

std::string ConfigFingerprint(const PlannerConfig& config) {
  std::uint64_t h = 0x6d3370c0ffeeull;
  for (const auto& [name, value] : DescribeConfig(config)) {
    for (char ch : name) h = Mix64(h ^ static_cast<unsigned char>(ch));
    h = Mix64(h ^ 0x3d);
    for (char ch : value) h = Mix64(h ^ static_cast<unsigned char>(ch));
    h = Mix64(h ^ 0x0a);
  }
  return Format("%016llx", static_cast<unsigned long long>(h));
}

const std::vector<PlannerPreset>& PlannerPresets() {
  static const std::vector<PlannerPreset> presets = MakePresets();
  return presets;
}

const PlannerPreset* FindPlannerPreset(std::string_view name) {
  for (const PlannerPreset& p : PlannerPresets())
    if (p.name == name) return &p;
  return nullptr;
}

PlannerConfig MakePlannerConfig(const std::string& preset,
                                const std::vector<std::pair<std::string, std::string>>& overrides,
                                const std::string& source, const std::string& field,
                                const std::string& overrides_field) {
  const PlannerPreset* p = FindPlannerPreset(preset);
  if (!p) {
    std::string names;
    for (const PlannerPreset& q : PlannerPresets()) names += (names.empty() ? "" : ", ") + q.name;
    throw InputError(source, field, "unknown planner '" + preset + "' (expected one of " + names + ")");
  }
  PlannerConfig config;
  for (const auto& [name, value] : p->overrides) SetPlannerParam(&config, name, value, "planner preset " + p->name);
  const std::string prefix = overrides_field.empty() ? field + ".set" : overrides_field;
  const std::string join = prefix.rfind("--", 0) == 0 ? " " : ".";
  for (const auto& [name, value] : overrides) SetPlannerParam(&config, name, value, source, prefix + join + name);
  // Combinations no single parameter's range can refuse (planning/rollout.hpp).
  if (config.nbm3p.rollout.model == "fast" && config.nbm3p.rollout.collision_model == CollisionModel::kHypothesis)
    throw InputError(source, prefix + join + "rollout.collision_model",
                     "paper or avoidable with rollout.model = fast (hypothesis needs the exact model)");
  return config;
}

std::string ParamsMarkdownTable() {
  const PlannerConfig defaults;
  std::ostringstream out;
  out << "| parameter | default | unit | valid | meaning |\n|---|---|---|---|---|\n";
  for (const ParamInfo& p : PlannerParams()) {
    std::string valid;
    switch (p.kind) {
      case ParamKind::kReal:
        valid = Format("[%g, %g]", p.min, p.max);
        break;
      case ParamKind::kInt:
        valid = Format("[%.0f, %.0f]", p.min, p.max);
        break;
      case ParamKind::kBool:
        valid = "true, false";
        break;
      case ParamKind::kChoice:
        for (std::size_t i = 0; i < p.choices.size(); ++i) valid += (i ? ", " : "") + p.choices[i];
        break;
    }
    std::string def = p.get(defaults);
    if (p.kind == ParamKind::kReal) def = Format("%g", std::stod(def));
    out << "| `" << p.name << "` | " << def << " | " << p.unit << " | " << valid << " | " << p.doc << " |\n";
  }
  return out.str();
}

}  // namespace m3p
