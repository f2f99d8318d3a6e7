#pragma once
// Information first: the exploratory motion of a belief that NBM3P cannot plan for yet.
//
// Algorithm 1 at a kidnap pose that sees no landmark (or only one) leaves thousands of equally likely
// sample modes: the data do not single out a few hypotheses, and NBM3P's targets, candidates and
// rollouts (one per mode, modes^2 rollouts) are neither meaningful nor affordable. Not in the paper:
// while the belief holds more than `max_planning_modes` modes, the robot makes short exploratory
// motions chosen on the belief itself, and NBM3P takes over once the observations have cut the belief
// down to a few modes.
//
// An exploratory motion is a body-frame primitive: turn in place by `turn` (at omega_max), then drive
// straight `drive_m` (at v_max). Every mode (weight w_i, mean mu_i) is moved noise-free along the
// primitive:
//   - risk = sum of w_i over the modes whose robot disk collides on the way: if the robot were there,
//     it would hit an obstacle (without a bump sensor a collision ends the episode; with one,
//     `bump_sensing`, the mode stops at the contact, the step at which it bumps is part of its
//     signature below, and the risk is 0);
//   - information = the entropy (nats) of the observation signatures of the other modes, where a
//     mode's signature is the sequence of the ID multisets it is *certain* to see (the filter's own
//     test, LandmarkSensor::PredictVisible with the mode's margins: a "maybe" landmark is held neither
//     for nor against a mode) at the `checkpoints` along the drive. Observations are deterministic
//     given the mode, so this entropy is (a lower bound on) the mutual information between the mode
//     and what the robot will sense: the expected reduction of the belief's entropy over its modes
//     the motion brings, given that it does not collide.
// The choice: among the primitives whose risk is at most `max_collision_risk`, those within
// `info_tolerance` (relative) of the most informative one, and of them the smallest turn, then the
// longest drive: the robot goes on in the direction it already moves in unless another is clearly
// more informative (going back and forth between equally good choices would learn nothing). When no
// admissible primitive is informative, the same rule picks straight on as far as admissible (it
// moves the modes apart and the next choice sees new places). When no primitive at all is within
// the bound, `admissible` is false and the caller ends the episode honestly.
//
// Pure and deterministic; parallel over modes through the executor (each mode writes its own slot,
// reductions in mode order).

#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/planning/models.hpp"

namespace m3p {

struct ExplorationParams {
  /// NBM3P plans for beliefs of at most this many modes; larger beliefs explore first.
  int max_planning_modes = 64;
  /// A larger belief that no exploratory motion can move within the risk bound (a blind robot among
  /// hundreds of look-alike rooms: every primitive drives some modes into walls) is planned for by
  /// NBM3P after all, with the fast rollout model (modes^2 exact rollouts would cost minutes), instead
  /// of ending `unsolvable: no_admissible_motion` (issue 18: rooms:256 with the default planner).
  bool plan_large_when_stuck = true;
  /// ... for beliefs of at most this many modes: NBM3P's target ranking compares every mode's views with
  /// every other's (a blind pose's thousands of lattice modes would take minutes per replan); a larger
  /// belief that cannot explore ends unsolvable as before.
  int plan_large_max_modes = 512;
  /// Turn angles of the primitives [rad], in the order ties are broken.
  std::vector<double> turns_rad = {0.0,           0.7853981634, -0.7853981634, 1.5707963268,
                                   -1.5707963268, 2.3561944902, -2.3561944902, 3.1415926536};
  /// Drive lengths of the primitives [m], in the order ties are broken; those above max_drive_m are
  /// left out, and the longest one is doubled while it stays within max_drive_m.
  std::vector<double> drives_m = {0.25, 0.5, 1.0};
  double max_drive_m = 1.0;
  /// The robot has a bumper (ExecutionParams::bump_sensing, copied in by the recovery): a mode that
  /// would collide stops at the contact and its outcome is the step at which it bumps (an outcome
  /// like a view, so part of the information); risk counts nothing then (a bump is no failure).
  bool bump_sensing = false;
  /// The robot's last step was a bump (set by the recovery): it is in contact ahead, so a primitive
  /// without a turn would bump at once. Such primitives are not chosen (the modes' means, short of the
  /// contact within their tolerance, would predict a drive and learn nothing from it, again and again).
  bool blocked_ahead = false;
  /// Largest admissible weight of the modes a primitive would make collide.
  double max_collision_risk = 0.05;
  /// Extra clearance [m] added to the robot radius when a mode's path is checked (the modes' means
  /// are estimates).
  double clearance_m = 0.0;
  /// Signature checkpoints along the drive, as fractions of its length (the end is always one).
  std::vector<double> checkpoints = {0.5, 1.0};
  /// While exploring, a mode whose robot disk (radius shrunk by this margin) collides is removed: the robot
  /// is still free, so it is not where the motion would have hit something (the lattice is dense enough
  /// that a free truth keeps free samples around it; see true_mode_lost in the records). The risk of a
  /// primitive is the weight of exactly these modes, so what a motion risks is what it teaches.
  double constraint_margin_m = 0.0;
  /// Primitives within this fraction of the most informative one count as equally informative.
  double info_tolerance = 0.1;
  /// Most exploratory motions of one recovery before it gives up (termination "unsolvable") ...
  int max_motions = 400;
  /// ... or this many in a row that are not expected to tell modes apart.
  int max_uninformative_motions = 0;
  /// With a bumper (bump_sensing) a drive tells something even where no view differs (it may bump), so
  /// drives are longer and uninformative ones allowed: these replace max_drive_m and
  /// max_uninformative_motions then (issue 8's closing study: profiles/ALGORITHMS.md).
  double bump_max_drive_m = 4.0;
  int bump_max_uninformative_motions = 3;
  std::size_t parallel_grain = 64;  ///< modes per task
};

/// The fields of ExplorationParams as parameters (sim/params.cpp mounts them as "exploration.*").
const ParamDecls<ExplorationParams>& ExplorationParamDecls();

/// One evaluated primitive.
struct ExplorationMotion {
  double turn_rad = 0.0;
  double drive_m = 0.0;
  double risk = 0.0;         ///< weight of the modes that would collide (0 with bump_sensing)
  double bump = 0.0;         ///< weight of the modes that would bump (bump_sensing)
  double information = 0.0;  ///< entropy of the surviving modes' signatures [nats]
  std::vector<Control> controls;
};

struct ExplorationChoice {
  bool admissible = false;  ///< some primitive is within the risk bound
  /// The smallest risk of an informative primitive (any risk; 1 + when none is informative): what the
  /// robot would have to accept to learn something with one primitive.
  double min_informative_risk = 2.0;
  int best = -1;  ///< index into `motions`
  std::vector<ExplorationMotion> motions;
};

/// The controls of a primitive: turn in place by turn_rad at <= omega_max, then drive drive_m at <=
/// v_max, each over a whole number of periods.
std::vector<Control> PrimitiveControls(double turn_rad, double drive_m, const UnicycleParams& params);

/// The drive lengths of `params` (drives_m within max_drive_m, the longest doubled up to it).
std::vector<double> ExplorationDrives(const ExplorationParams& params);

/// The signature checkpoints of a primitive (turn, then drive_m): 1-based control counts along the
/// drive at the fractions `checkpoints`, ascending, the last control always one.
std::vector<int> PrimitiveCheckSteps(const std::vector<Control>& controls, double drive_m, const UnicycleParams& up,
                                     const std::vector<double>& checkpoints);

/// What a hypothesis does under a primitive, moved noise-free from `start`.
struct PrimitiveOutcome {
  bool collides = false;    ///< its disk (radius) collides on the way
  int contact_step = -1;    ///< the control at which it collides (it stays where it was before it)
  std::uint64_t signature = 0;  ///< the IDs it is certain to see at the checkpoints (and, with a bumper, where it bumps)
  Pose end = Pose::Zero();  ///< where it ends: after the last control, or before the contact
};
PrimitiveOutcome FollowPrimitive(const Models& models, const Pose& start, const VisibilityMargins& margins,
                                 const std::vector<Control>& controls, const std::vector<int>& checks, double radius,
                                 bool bump_sensing);

/// Evaluates every primitive of `params` on `belief` and chooses one (see the header comment).
/// `measurement`: the filter's association parameters (the visibility margins of its predictions).
ExplorationChoice ChooseExplorationMotion(const GaussianMixture& belief, const Models& models,
                                          const ExplorationParams& params, const MeasurementUpdateParams& measurement,
                                          const Executor& ex = Serial());

}  // namespace m3p
