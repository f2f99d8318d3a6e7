#pragma once
// Gaussian-mixture belief (eq. 1): b_k = sum_i w_i N(mu_i, Sigma_i), one EKF per mode.
//
// Update (eq. 2, eq. 3 and Algorithm 2 of the paper), per observation:
//   1. every mode runs its own association and EKF update (measurement_update.hpp), giving D_i^2;
//   2. w'_i = w_i exp(-D_i^2 / 2), normalised (computed in the log domain);
//   3. Algorithm 2's duration factor: if n_h != n_z or n_h != n_{z and h}, then
//        alpha = max(1 + n_z - n_zh, 1 + n_h - n_zh), beta += dt, gamma = exp(-c alpha beta),
//      else beta = max(beta - 1, 0) and gamma = 1 (the paper leaves gamma unassigned on that branch;
//      a mode that agrees with the observation is not penalised);
//   4. w_i = w'_i gamma, normalised again (the paper multiplies after normalising);
//   5. modes of negligible weight are removed and the weights renormalised (PruneRule: the paper's
//      w_i < delta_w, or by default the "negligible contribution" reading that never removes modes
//      the data do not single out, see PruneNegligible);
//   6. near-identical modes (position within merge_distance_m and wrapped heading within
//      merge_angle_rad of a heavier mode) are merged by moment matching.
// Invariants after every public mutation: weights positive and summing to 1, covariances
// symmetric positive definite, headings wrapped.

#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

/// Which modes the weight update removes (step 5).
enum class PruneRule {
  /// The paper's rule: every mode with w_i < delta_w (the heaviest is kept). Leaves a single mode when
  /// thousands of equally likely modes each weigh less than delta_w: a confident wrong belief.
  kPaper,
  /// The paper's words, "modes with negligible contribution to the belief": a mode is removed only when
  /// w_i < delta_w and w_i < prune_relative x w_max, lightest first, while the removed modes together
  /// weigh at most prune_mass_budget. Equally likely modes are never removed, however many.
  kNegligible,
  /// kNegligible, and only modes that have failed to explain a measurement (Mode::unexplained > 0: an
  /// unexpected observation or a certain landmark missed) or whose weight fell below
  /// prune_strong_relative x w_max (overwhelming evidence: 27.6 nats). A light mode that has explained everything
  /// it was shown stays: its weight against a look-alike reflects where the lattice put its sample, how
  /// many samples merged into it and the EKF's over-confidence (a true mode's NIS of 15 at 6 sigma of
  /// its own covariance, measured), not evidence that it is wrong. m3p's default.
  kUnexplained,
};

/// When a mode is impossible because the robot, had it been there, would be in collision (the
/// constraint information of the paper's Proposition 1; applied during execution and in rollouts).
enum class ImpossibleRule {
  kMeanInObstacle,  ///< the mode's mean lies inside an obstacle
  kRobotDisk,       ///< the robot disk at the mean, shrunk by the mode's uncertainty, collides (RemoveColliding)
};

struct GmmParams {
  double delta_w = 0.01;  ///< modes below this normalised weight may be removed (the paper's delta_w)
  PruneRule prune_rule = PruneRule::kUnexplained;
  double prune_relative = 0.01;           ///< kNegligible: ... and lighter than this fraction of the heaviest mode
  double prune_mass_budget = 0.01;        ///< kNegligible: the removed modes together weigh at most this
  double prune_strong_relative = 1e-12;   ///< kUnexplained: below this x w_max a mode may go anyway
  double gamma_rate = 1e-4;               ///< c of gamma = exp(-c alpha beta) in Algorithm 2
  double merge_distance_m = 0.05;         ///< merge modes closer than this ...
  double merge_angle_rad = 0.0523598776;  ///< ... and within this heading difference (3 degrees)
  MeasurementUpdateParams measurement;
  std::size_t parallel_grain = 64;  ///< modes per task when updating in parallel
  ImpossibleRule impossible_rule = ImpossibleRule::kRobotDisk;
  double impossible_margin_sigmas = 1.0;  ///< kRobotDisk: shrink the disk by this many sigma_p ...
  double impossible_min_margin_m = 0.05;  ///< ... and at least this much
};

/// The fields of GmmParams as parameters (sim/params.cpp mounts them as "gmm.*").
const ParamDecls<GmmParams>& GmmParamDecls();

struct Mode {
  Gaussian g;
  double weight = 0.0;
  double beta = 0.0;    ///< Algorithm 2's mismatch duration
  int label = 0;        ///< stable identity for reporting (survives merges as the heavier mode's)
  int unexplained = 0;  ///< updates with an unexpected observation or a missed certain landmark (kUnexplained)
};

/// What one update did, for observers and the lost detector.
struct GmmUpdateStats {
  int modes_before = 0;
  int modes_after = 0;
  int pruned = 0;
  double pruned_mass = 0.0;  ///< total weight of the pruned modes (before renormalisation)
  int merged = 0;
};

class GaussianMixture {
 public:
  GaussianMixture() = default;
  explicit GaussianMixture(std::vector<Mode> modes) : modes_(std::move(modes)) { Normalize(); }

  const std::vector<Mode>& modes() const { return modes_; }
  std::vector<Mode>& mutable_modes() { return modes_; }
  std::size_t size() const { return modes_.size(); }
  bool empty() const { return modes_.empty(); }
  const Mode& operator[](std::size_t i) const { return modes_[i]; }

  /// Index of the heaviest mode (lowest index among equals).
  std::size_t MostLikely() const;

  /// EKF prediction of every mode.
  void Predict(const UnicycleModel& model, const Control& u, const Executor& ex = Serial());

  /// Steps 1-6 above. `dt_s` is Algorithm 2's beta increment.
  GmmUpdateStats Update(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                        const GmmParams& params, double dt_s, const Executor& ex = Serial());

  /// Same as Update but prunes modes lighter than `relative_delta_w` times the heaviest (used while
  /// Algorithm 1 still holds thousands of sample modes, where no mode can reach delta_w). With
  /// params.prune_rule kUnexplained, a mode that has explained every observation so far goes only
  /// below `explained_relative_delta_w` times the heaviest (at or above relative_delta_w: every mode alike).
  GmmUpdateStats UpdateRelative(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                const GmmParams& params, double dt_s, double relative_delta_w,
                                double explained_relative_delta_w, const Executor& ex = Serial());

  void Normalize();
  /// Removes modes with weight < threshold (never the heaviest); renormalises. Returns the count.
  int Prune(double threshold);
  /// Removes modes with weight < threshold and < relative x (heaviest weight), lightest first (ties:
  /// the higher index first), as long as the removed weight in total stays <= mass_budget;
  /// renormalises. Returns the count. Prune(t) is PruneNegligible(t, 1, infinity).
  /// only_unexplained (kUnexplained): candidates are the modes with unexplained > 0 or a weight below
  /// strong_relative x w_max.
  int PruneNegligible(double threshold, double relative, double mass_budget, double* removed_mass = nullptr,
                      bool only_unexplained = false, double strong_relative = 0.0);
  /// Step 5 with the rule of `params`.
  int PruneWith(const GmmParams& params);
  /// Removes modes whose mean's position is blocked (inside an obstacle): the robot cannot be there.
  int RemoveImpossible(const CollisionMap& map);
  /// Removes modes where the robot would be in collision: the disk of radius
  /// robot_radius_m - max(min_margin_m, margin_sigmas x sigma_p) at the mean is not free (sigma_p: the
  /// mode's largest position standard deviation; the radius is at least 0, the point test). A robot that
  /// has not collided is not where its disk would touch an obstacle, up to the mode's uncertainty.
  /// Keeps the belief when every mode would go. Returns the count.
  int RemoveColliding(const CollisionMap& map, double robot_radius_m, double margin_sigmas, double min_margin_m);
  /// The bump measurement of a robot with a bumper (ExecutionParams::bump_sensing): control u was
  /// commanded and the bumper stopped the robot where it was, so the robot is where u drives its disk
  /// into an obstacle. Instead of Predict: every mode's noise-free prediction x' = f(mu, u) is tested
  /// with the tolerance t = clamp(tolerance_sigmas x sigma_p(x'), min_tolerance_m, max_tolerance_m)
  /// (sigma_p: the largest position standard deviation of the EKF-predicted covariance):
  ///   - the disk of radius robot_radius_m + t at x' is free: u would not have bumped there; the mode
  ///     is removed;
  ///   - otherwise the mode stays, unchanged: the robot did not move (the contact gates the modes; it
  ///     does not move their means, which the landmark updates place).
  /// Weights renormalise. Returns the count removed; the belief is empty when no mode explains the bump.
  /// contact_update: a kept mode of a forward drive is then updated with the contact as a measurement
  /// (one EKF update of its distance to contact along its heading, numerically linearised, observed as
  /// half a step), which moves it along the directions its covariance allows.
  int ApplyBump(const CollisionMap& map, const UnicycleModel& model, const Control& u, double robot_radius_m,
                double tolerance_sigmas, double min_tolerance_m, double max_tolerance_m = 0.5,
                bool contact_update = false);
  /// RemoveImpossible or RemoveColliding, by params.impossible_rule.
  int RemoveImpossibleWith(const CollisionMap& map, double robot_radius_m, const GmmParams& params);
  /// Merges near-identical modes (step 6). Returns the number of modes absorbed.
  int Merge(double distance_m, double angle_rad);

 private:
  // Removes the modes with drop[i] set (`count` of them) and renormalises.
  void RemoveMarked(const std::vector<char>& drop, int count);
  GmmUpdateStats UpdateImpl(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                            const GmmParams& params, double dt_s, double threshold, double explained_threshold,
                            bool relative, const Executor& ex);
  std::vector<Mode> modes_;
};

/// Step 5's selection, the one implementation of the prune rules for the belief (GaussianMixture::Prune,
/// PruneNegligible) and for the fast rollout's hypothetical beliefs (planning/rollout.cpp).
///
/// SelectBelowThreshold (PruneRule::kPaper): every mode with w_i < threshold, but never the heaviest
/// (the first of equals). SelectNegligibleModes (kNegligible, and kUnexplained when `eligible` is given):
/// the modes with w_i < min(threshold, relative x w_max) (and, with `eligible`, eligible[i] or w_i <
/// strong_relative x w_max) are removed lightest first (ties: the higher index first) while the removed
/// weight, as a fraction of `total` (the weights' sum), stays within mass_budget. Both set (*drop)[i] = 1
/// for each removed mode (0 otherwise) and return how many; *removed_mass receives the removed fraction.
int SelectBelowThreshold(const std::vector<double>& w, double threshold, std::vector<char>* drop);
int SelectNegligibleModes(const std::vector<double>& w, double total, double threshold, double relative,
                          double mass_budget, const std::vector<char>* eligible, double strong_relative,
                          std::vector<char>* drop, double* removed_mass = nullptr);

/// Moment-matched merge of a set of modes (wrapped headings), weights summed.
Mode MergeModes(const std::vector<const Mode*>& parts);

}  // namespace m3p
